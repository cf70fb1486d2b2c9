"""What a gait optimisation asks for: domains, speed, friction, limits (the paper's C1-C4).

A :class:`GaitProblem` is a plain description, independent of how it is transcribed: the ordered
contact domains of one step (a phase each), the impact that closes the step, the design friction,
the target speed and the physical limits. :mod:`.transcription` turns it into a nonlinear program.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from slippery_biped_env.hybrid import Domain

__all__ = ["GaitProblem", "Phase"]


@dataclass(frozen=True)
class Phase:
    """One contact domain of the step, collocated on ``intervals`` Hermite-Simpson intervals."""

    domain: Domain
    intervals: int = 10
    min_duration_s: float = 0.01
    max_duration_s: float = 1.2

    def __post_init__(self) -> None:
        if self.domain is Domain.FLIGHT:
            raise ValueError("a walking gait has no flight phase")
        if self.intervals < 2:
            raise ValueError(f"a phase needs at least 2 intervals, not {self.intervals}")
        if not 0 < self.min_duration_s < self.max_duration_s:
            raise ValueError("phase durations need 0 < min_duration_s < max_duration_s")


@dataclass(frozen=True)
class GaitProblem:
    """A periodic one-step walking gait to optimise.

    ``phases`` run from just after the impact to just before the next one; ``impact`` is
    ``"stick"`` (sticking impact) or ``"slip"`` (slipping impact, the new stance foot then
    sliding in the direction of the first phase's slip domain). The step cost is
    ``int u^T u dt``. ``slip_distance_m`` (slippery gaits) fixes how far the stance foot slides.
    """

    family: str
    speed_mps: float
    phases: tuple[Phase, ...]
    impact: str = "stick"
    design_mu: float = 1.0
    robot: str = "amber3m"
    phase_variable: str = "linear"
    epsilon: float = 20.0  # 1/s, convergence rate of the virtual constraints on the orbit (C1)
    joint_speed_limit_rps: float = 4.0
    min_knee_rad: float = 0.0  # no hyperextension
    max_pitch_rad: float = 0.2  # the testbed's torso cap
    clearance_m: float = 0.04  # swing-foot height at mid-step, at least
    min_normal_force_n: float = 20.0
    min_liftoff_speed_mps: float = 0.05  # old stance foot leaving the ground after the impact
    min_touchdown_speed_mps: float = 0.05  # swing foot moving down at touchdown
    stick_cone_margin: float = 0.0  # stick phases keep |lambda_x| <= (1 - margin) mu lambda_z
    slip_distance_m: float | None = None
    min_slip_speed_mps: float = 0.0
    name: str = field(default="")

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_mps) and self.speed_mps > 0):
            raise ValueError(f"speed must be positive, not {self.speed_mps}")
        if not (math.isfinite(self.design_mu) and self.design_mu > 0):
            raise ValueError(f"design mu must be positive, not {self.design_mu}")
        if self.impact not in ("stick", "slip"):
            raise ValueError(f"impact must be 'stick' or 'slip', not {self.impact!r}")
        if not self.phases:
            raise ValueError("a gait needs at least one phase")
        if self.impact == "slip" and self.phases[0].domain.kind != "slip":
            raise ValueError("after a slipping impact the first phase must be a slip domain")
        if self.phases[-1].domain is not Domain.STICK:
            raise ValueError("the step must end sticking (the impact law assumes it)")
        if not self.name:
            object.__setattr__(self, "name", f"{self.family}-{self.speed_mps:.2f}")

    @property
    def impact_slip_direction(self) -> int:
        """sigma of the new stance foot after a slipping impact (0 for a sticking impact)."""
        return self.phases[0].domain.slip_direction if self.impact == "slip" else 0

    @classmethod
    def sticky(
        cls, speed_mps: float, *, design_mu: float = 1.0, intervals: int = 12, **kwargs
    ) -> GaitProblem:
        """The conventional gait: one stick domain closed by a sticking impact."""
        return cls(
            family="sticky",
            speed_mps=speed_mps,
            phases=(Phase(Domain.STICK, intervals, 0.2, 1.2),),
            impact="stick",
            design_mu=design_mu,
            **kwargs,
        )

    @classmethod
    def slippery(
        cls,
        speed_mps: float,
        *,
        design_mu: float = 0.1,
        slip_distance_m: float = 0.03,
        intervals: tuple[int, int] = (12, 24),
        **kwargs,
    ) -> GaitProblem:
        """The paper's gait: slipping impact, forward slip, then stick until the next impact.

        The stance foot slides ``slip_distance_m`` forward at the start of every step; left free
        the optimum slides only millimetres (the slip phase shrinks to its shortest), so the
        paper's ~3 cm is imposed. The stick phase keeps a 10 % margin inside the friction cone, so
        that the designed sequence (``I:0->s``, ``s->0``) does not pick up extra slips.
        """
        slip, stick = intervals
        return cls(
            family="slippery",
            speed_mps=speed_mps,
            phases=(
                Phase(Domain.SLIP_FORWARD, slip, 0.02, 0.6),
                Phase(Domain.STICK, stick, 0.1, 1.2),
            ),
            impact="slip",
            design_mu=design_mu,
            slip_distance_m=slip_distance_m,
            **{"stick_cone_margin": 0.1, **kwargs},
        )
