"""A solved gait as plain data: the :class:`Gait` object and its JSON file format.

Gaits ship with the package as JSON (never pickle): anyone can read, diff and validate them, and
loading one from an untrusted source runs no code. A file holds the virtual-constraint parameters
(alpha, p0, p1), the domain sequence, design friction and speed, the collocated orbit, the cost and
solver statistics, and the stability analysis of the orbit in the hybrid simulator.

States are in MuJoCo dof order with the model's first leg (``stance_leg``) in stance.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slippery_biped_env.atomic import write_text
from slippery_biped_env.control import (
    DEFAULT_PD_GAINS,
    REFERENCE_CONTROLLERS,
    InputOutputLinearizing,
    OutputPD,
)
from slippery_biped_env.hybrid import Domain
from slippery_biped_env.metrics import mcot_plus, positive_power

__all__ = ["FORMAT", "Gait", "GaitFileError", "OrbitPhase"]

FORMAT = "slippery_biped_env.gait"
FORMAT_VERSION = 1


class GaitFileError(ValueError):
    """A gait file that is not valid: the message names the problem."""


@dataclass(frozen=True)
class OrbitPhase:
    """The collocated orbit over one contact domain: node times and values (one row a node)."""

    domain: Domain
    time: np.ndarray  # (K,), s from the start of the step
    q: np.ndarray  # (K, n)
    qd: np.ndarray  # (K, n)
    u: np.ndarray  # (K, m), N m, MuJoCo actuator order
    force: np.ndarray  # (K, 2), (lambda_x, lambda_z) at the stance foot, N


@dataclass(frozen=True)
class Gait:
    """A periodic walking gait: HZD parameters plus the orbit they came from."""

    name: str
    family: str
    robot: str
    stance_leg: str
    speed_mps: float
    design_mu: float
    impact: str
    phase_variable: str
    epsilon: float
    alpha: np.ndarray  # (4, 5) Bezier coefficients, outputs (sk, sh, nsh, nsk)
    p0: float  # m, phase position at the start of the step
    p1: float  # m, ... at its end
    step_length_m: float
    step_duration_s: float
    orbit: tuple[OrbitPhase, ...]
    post_impact: tuple[np.ndarray, np.ndarray]  # (q, qd) at the start of the step
    pre_impact: tuple[np.ndarray, np.ndarray]  # (q, qd) just before the closing impact
    impulse: np.ndarray  # (Lambda_x, Lambda_z) of the closing impact, N s
    cost: float  # int u^T u dt over one step, N^2 m^2 s
    solver: dict[str, Any] = field(default_factory=dict)
    analysis: dict[str, Any] = field(default_factory=dict)

    @property
    def domains(self) -> tuple[Domain, ...]:
        return tuple(phase.domain for phase in self.orbit)

    @property
    def mcot_plus(self) -> float:
        """Positive mechanical cost of transport of the orbit: positive motor work / (m g L).

        Uses ``analysis["total_mass_kg"]``, ``["gravity_mps2"]`` and ``["actuator_dofs"]`` (the
        joint each torque acts on); integrated by the trapezoidal rule on the collocation nodes.
        """
        mass, gravity = self.analysis["total_mass_kg"], self.analysis["gravity_mps2"]
        actuated = np.asarray(self.analysis["actuator_dofs"], dtype=int)  # u's order
        work = sum(
            float(np.trapezoid(positive_power(phase.u, phase.qd[:, actuated]), phase.time))
            for phase in self.orbit
        )
        return mcot_plus(work, mass, gravity, self.step_length_m)

    def controller_gait(self) -> tuple[np.ndarray, float, float]:
        """(alpha, p0, p1): what the HZD controllers take."""
        return self.alpha.copy(), self.p0, self.p1

    def reference_controller(
        self,
        name: str,
        *,
        pd_gains: tuple[float, float] = DEFAULT_PD_GAINS,
        io_epsilon: float | None = None,
    ) -> InputOutputLinearizing | OutputPD:
        """The reference controller ``name`` ("pd" or "io") tracking this gait's virtual
        constraints; IO converges at ``io_epsilon`` (1/s; default: the gait's own epsilon)."""
        alpha, p0, p1 = self.controller_gait()
        if name == "pd":
            return OutputPD(alpha, p0, p1, *pd_gains, phase=self.phase_variable)
        if name == "io":
            epsilon = self.epsilon if io_epsilon is None else io_epsilon
            return InputOutputLinearizing(alpha, p0, p1, epsilon=epsilon, phase=self.phase_variable)
        raise ValueError(
            f"unknown reference controller {name!r}: choose from {REFERENCE_CONTROLLERS}"
        )

    # ----------------------------------------------------------------- files

    def to_dict(self) -> dict[str, Any]:
        data = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            **{
                key: value
                for key, value in asdict(self).items()
                if key not in ("orbit", "post_impact", "pre_impact", "alpha", "impulse")
            },
            "alpha": self.alpha.tolist(),
            "impulse": self.impulse.tolist(),
            "post_impact": {"q": self.post_impact[0].tolist(), "qd": self.post_impact[1].tolist()},
            "pre_impact": {"q": self.pre_impact[0].tolist(), "qd": self.pre_impact[1].tolist()},
            "orbit": [
                {
                    "domain": phase.domain.value,
                    "time": phase.time.tolist(),
                    "q": phase.q.tolist(),
                    "qd": phase.qd.tolist(),
                    "u": phase.u.tolist(),
                    "force": phase.force.tolist(),
                }
                for phase in self.orbit
            ],
        }
        return _plain(data)

    def save(self, path: str | Path) -> Path:
        """Write the gait as JSON, atomically (a crash never leaves half a file)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_text(path, json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> Gait:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
        except FileNotFoundError:
            raise GaitFileError(f"no gait file at {path}") from None
        except (ValueError, UnicodeDecodeError, RecursionError) as error:  # JSONDecodeError too
            raise GaitFileError(f"{path} is not valid JSON: {error}") from None
        return cls.from_dict(data, source=str(path))

    @classmethod
    def from_dict(cls, data: Any, source: str = "gait data") -> Gait:
        reader = _Reader(data, source)
        if reader.get("format", str) != FORMAT:
            raise GaitFileError(f"{source}: 'format' must be {FORMAT!r}")
        if reader.get("version", int) != FORMAT_VERSION:
            raise GaitFileError(
                f"{source}: unsupported version (this package reads {FORMAT_VERSION})"
            )
        robot = reader.get("robot", str)
        n = _robot_dofs(robot, source)
        alpha = reader.array("alpha", 2)
        if alpha.shape != (4, 5):
            raise GaitFileError(f"{source}: 'alpha' must be 4 x 5, not {alpha.shape}")
        orbit = tuple(
            reader.orbit_phase(i, n, alpha.shape[0]) for i in range(len(reader.get("orbit", list)))
        )
        if not orbit:
            raise GaitFileError(f"{source}: 'orbit' has no phases")
        impact = reader.choice("impact", ("stick", "slip"))
        if orbit[-1].domain is not Domain.STICK:
            raise GaitFileError(f"{source}: the orbit must end in the stick domain")
        if (impact == "slip") != (orbit[0].domain.kind == "slip"):
            raise GaitFileError(
                f"{source}: 'impact' {impact!r} does not match the first domain"
                f" {orbit[0].domain.value!r}"
            )
        analysis = reader.analysis(n, alpha.shape[0])
        p0, p1 = reader.number("p0"), reader.number("p1")
        if p0 == p1:
            raise GaitFileError(f"{source}: 'p0' and 'p1' must differ")
        return cls(
            name=reader.get("name", str),
            family=reader.get("family", str),
            robot=robot,
            stance_leg=reader.choice("stance_leg", ("left", "right")),
            speed_mps=reader.number("speed_mps", positive=True),
            design_mu=reader.number("design_mu", positive=True),
            impact=impact,
            phase_variable=reader.choice("phase_variable", ("linear", "exact")),
            epsilon=reader.number("epsilon", positive=True),
            alpha=alpha,
            p0=p0,
            p1=p1,
            step_length_m=reader.number("step_length_m", positive=True),
            step_duration_s=reader.number("step_duration_s", positive=True),
            orbit=orbit,
            post_impact=(
                reader.array("post_impact.q", 1, columns=n),
                reader.array("post_impact.qd", 1, columns=n),
            ),
            pre_impact=(
                reader.array("pre_impact.q", 1, columns=n),
                reader.array("pre_impact.qd", 1, columns=n),
            ),
            impulse=reader.array("impulse", 1, columns=2),
            cost=reader.number("cost"),
            solver=reader.get("solver", dict),
            analysis=analysis,
        )


def _robot_dofs(robot: str, source: str) -> int:
    """Number of generalised coordinates of a gait's robot (its MJCF compiled, nothing more)."""
    from slippery_biped_env.model import load_model

    try:
        return int(load_model(robot).nv)
    except ValueError as error:
        raise GaitFileError(f"{source}: field 'robot': {error}") from None


def _plain(value: Any) -> Any:
    """JSON-ready: numpy scalars and arrays to Python, enums to their values."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Domain):
        return value.value
    return value


#: The scalar fields of a converged stability record (see ``StabilityResult.as_dict``).
_STABILITY_NUMBERS = (
    "max_multiplier",
    "residual",
    "step_duration_s",
    "step_length_m",
    "peak_cone_usage",
    "positive_work_j",
    "slip_distance_m",
)


def _finite(value: int | float) -> bool:
    """math.isfinite, for JSON integers too large for a float as well (they are not finite)."""
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _numbers_only(value: Any) -> bool:
    """JSON numbers (not strings, not booleans) at every leaf of nested lists."""
    if isinstance(value, list):
        return all(_numbers_only(v) for v in value)
    return isinstance(value, (int, float)) and not isinstance(value, bool)


class _Reader:
    """Typed access to a parsed gait file, with errors that name the offending field."""

    def __init__(self, data: Any, source: str):
        if not isinstance(data, dict):
            raise GaitFileError(f"{source}: a gait file holds a JSON object")
        self.data, self.source = data, source

    def _lookup(self, key: str) -> Any:
        value: Any = self.data
        for part in key.replace("]", "").replace("[", ".").split("."):
            try:
                value = value[int(part)] if isinstance(value, list) else value[part]
            except (KeyError, IndexError, ValueError, TypeError):
                raise GaitFileError(f"{self.source}: missing field {key!r}") from None
        return value

    def get(self, key: str, kind: type | tuple[type, ...]) -> Any:
        value = self._lookup(key)
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
            names = " or ".join(k.__name__ for k in kinds)
            raise GaitFileError(f"{self.source}: field {key!r} must be a {names}")
        return value

    def orbit_phase(self, i: int, n: int, m: int) -> OrbitPhase:
        """One phase of the orbit: node arrays of matching length, times increasing."""
        key = f"orbit[{i}]"
        time = self.array(f"{key}.time", 1)
        phase = OrbitPhase(
            domain=self.domain(f"{key}.domain"),
            time=time,
            q=self.array(f"{key}.q", 2, columns=n, rows=time.size),
            qd=self.array(f"{key}.qd", 2, columns=n, rows=time.size),
            u=self.array(f"{key}.u", 2, columns=m, rows=time.size),
            force=self.array(f"{key}.force", 2, columns=2, rows=time.size),
        )
        if phase.domain is Domain.FLIGHT:
            raise GaitFileError(f"{self.source}: field '{key}.domain': a gait has no flight phase")
        if time.size < 2 or np.any(np.diff(time) <= 0):
            raise GaitFileError(f"{self.source}: field '{key}.time' must increase")
        return phase

    def number(self, key: str, *, positive: bool = False) -> float:
        value = self._lookup(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not _finite(value):
            raise GaitFileError(f"{self.source}: field {key!r} must be a finite number")
        if positive and value <= 0:
            raise GaitFileError(f"{self.source}: field {key!r} must be positive")
        return float(value)

    def analysis(self, n: int, m: int) -> dict[str, Any]:
        """The analysis record, with every field the package reads checked (n dofs, m motors)."""
        analysis = self.get("analysis", dict)
        self.number("analysis.total_mass_kg", positive=True)
        self.number("analysis.gravity_mps2", positive=True)
        dofs = self.get("analysis.actuator_dofs", list)
        if (
            len(dofs) != m
            or not all(isinstance(d, int) and not isinstance(d, bool) and 0 <= d < n for d in dofs)
            or len(set(dofs)) != m
        ):
            raise GaitFileError(
                f"{self.source}: field 'analysis.actuator_dofs' must list {m} distinct dof"
                f" indices in [0, {n})"
            )
        if "stability" in analysis:
            self.stability("analysis.stability", n)
        if "sampled_stability" in analysis:
            self.stability("analysis.sampled_stability", n)
            self.number("analysis.sampled_stability.reference_rate_hz", positive=True)
        if "walkable_mu" in analysis:
            self.walkable_mu("analysis.walkable_mu")
        return analysis

    def walkable_mu(self, key: str) -> None:
        """The measured walkable range: per reference controller the lowest grid mu from which
        the gait walks (a positive number, or null for none), and how it was measured."""
        self.get(key, dict)
        for controller in REFERENCE_CONTROLLERS:
            if self._lookup(f"{key}.{controller}") is not None:
                self.number(f"{key}.{controller}", positive=True)
        self.number(f"{key}.walk_rate", positive=True)
        self.array(f"{key}.grid", 1)
        self.get(f"{key}.episodes_per_mu", int)
        self.number(f"{key}.seconds", positive=True)
        self.get(f"{key}.env_id", str)
        self.number(f"{key}.reference_rate_hz", positive=True)
        self.get(f"{key}.version", str)

    def stability(self, key: str, n: int) -> None:
        """A stability record as :func:`~slippery_biped_env.gait.poincare.analyse_gait` writes."""
        self.get(key, dict)
        self.number(f"{key}.mu", positive=True)
        self.array(f"{key}.pd_gains", 1, columns=2)
        self.number(f"{key}.orbit_peak_cone_usage")
        for controller in ("io", "pd"):
            entry = f"{key}.{controller}"
            record = self.get(entry, dict)
            if "converged" in record and not self.get(f"{entry}.converged", bool):
                self.get(f"{entry}.error", str)
                continue
            for name in _STABILITY_NUMBERS:
                self.number(f"{entry}.{name}")
            self.get(f"{entry}.newton_iterations", int)
            self.array(f"{entry}.fixed_point", 1)
            self.array(f"{entry}.pre_impact_q", 1, columns=n)
            self.array(f"{entry}.pre_impact_qd", 1, columns=n)
            self.array(f"{entry}.multipliers", 2, columns=2)
            edges = self.get(f"{entry}.edges", list)
            if not all(isinstance(edge, str) for edge in edges):
                raise GaitFileError(f"{self.source}: field '{entry}.edges' must list strings")

    def choice(self, key: str, options: tuple[str, ...]) -> str:
        value = self.get(key, str)
        if value not in options:
            raise GaitFileError(f"{self.source}: field {key!r} must be one of {options}")
        return value

    def domain(self, key: str) -> Domain:
        value = self.get(key, str)
        try:
            return Domain(value)
        except ValueError:
            names = [d.value for d in Domain]
            raise GaitFileError(f"{self.source}: field {key!r} must be one of {names}") from None

    def array(
        self, key: str, ndim: int, *, columns: int | None = None, rows: int | None = None
    ) -> np.ndarray:
        value = self._lookup(key)
        if not _numbers_only(value):
            raise GaitFileError(f"{self.source}: field {key!r} must be numeric")
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError):  # JSON integers can exceed any float
            raise GaitFileError(f"{self.source}: field {key!r} must be numeric") from None
        if array.ndim != ndim or array.size == 0:
            raise GaitFileError(f"{self.source}: field {key!r} must be a {ndim}-d array")
        if columns is not None and array.shape[-1] != columns:
            raise GaitFileError(f"{self.source}: field {key!r} needs {columns} columns")
        if rows is not None and array.shape[0] != rows:
            raise GaitFileError(f"{self.source}: field {key!r} needs {rows} rows (one per node)")
        if not np.isfinite(array).all():
            raise GaitFileError(f"{self.source}: field {key!r} holds non-finite numbers")
        return array
