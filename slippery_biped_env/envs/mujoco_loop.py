"""The MuJoCo backend's blocks in compiled code: one C call per control period.

:class:`~.mujoco_backend.MujocoBackend` runs its Python once per block: once per sample
interval under a sample clock (1 ms in v2), once per ``mj_step`` without one (v0, v1): the
contacts and modes, the reference sample, the ``mj_step``s and the running totals. Two steps
cost MuJoCo about 15 us and the Python around them about four times that.
:class:`CompiledBlocks` runs all the blocks of a period in one C function (``mujoco_loop.c``),
linked against the MuJoCo library that the ``mujoco`` wheel ships and holding the reference
controller's CasADi functions generated into the same file. The C is the Python block operation
for operation, so both give the same numbers bit for bit (the tests hold them to it); the Python
block stays as the reference implementation, and as the path taken without a C compiler or with
``SLIPPERY_BIPED_COMPILE=0``.

Python keeps the backend's state between periods (so ``get_state`` and ``set_state`` see no
difference): each call copies it into the C's ``LoopState``, and back.
"""

from __future__ import annotations

import ctypes
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import casadi as ca
import mujoco
import numpy as np

from slippery_biped_env.dynamics.compiled import compile_source, generate_c, with_dense_outputs

if TYPE_CHECKING:
    from slippery_biped_env.envs.mujoco_backend import MujocoBackend

__all__ = ["MODES", "TOTALS", "CompiledBlocks"]

#: The foot modes as the C code numbers them (and as ``STANCE_MODES`` gives them to the
#: reference controller).
MODES = ("stick", "slip", "flight")
#: The backend's running totals, in the C's order.
TOTALS = ("motor_work", "positive_work", "friction_work", "slip_distance")
_SOURCE = Path(__file__).with_name("mujoco_loop.c")
_MUJOCO = Path(mujoco.__file__).resolve().parent
_missing_warned: list[bool] = []  # (one warning per process)


def _structures(motors: int) -> tuple[Any, Any, Any]:
    """ctypes mirrors of the C structs, for ``motors`` actuators (the C's ``NU``)."""
    doubles, ints = ctypes.c_double * motors, ctypes.c_int * motors

    class LoopState(ctypes.Structure):
        _fields_ = [
            ("stance", ctypes.c_int),
            ("contact", ctypes.c_int * 2),
            ("modes", ctypes.c_int * 2),
            ("since_sample", ctypes.c_int),
            ("torque_stance", ctypes.c_int),
            ("steps", ctypes.c_int),
            ("events", ctypes.c_int),
            ("left_ground_s", ctypes.c_double * 2),
            ("forces", ctypes.c_double * 4),
            ("reference_motor", doubles),
            ("reference_raw", doubles),
            ("totals", ctypes.c_double * 4),
        ]

    class LoopConfig(ctypes.Structure):
        _fields_ = [
            ("floor", ctypes.c_int),
            ("foot_geoms", ctypes.c_int * 2),
            ("foot_sites", ctypes.c_int * 2),
            ("steps_per_sample", ctypes.c_int),
            ("resample_at_impact", ctypes.c_int),
            ("actuated_dofs", ints),
            ("orders", ints * 2),
            ("patches", ctypes.c_int),
            ("reach_m", ctypes.c_double),
            ("slip_speed_mps", ctypes.c_double),
            ("min_swing_s", ctypes.c_double),
            ("timestep_s", ctypes.c_double),
            ("stance_low", doubles * 2),
            ("stance_high", doubles * 2),
            ("default_mu", ctypes.c_double),
            ("patch_bounds", ctypes.POINTER(ctypes.c_double)),
        ]

    class EventRecord(ctypes.Structure):
        _fields_ = [
            ("time", ctypes.c_double),
            ("kind", ctypes.c_int),
            ("foot", ctypes.c_int),
            ("before", ctypes.c_int),
            ("after", ctypes.c_int),
        ]

    return LoopState, LoopConfig, EventRecord


def _source(functions: list[ca.Function], motors: int) -> bytes:
    """CasADi's C of the two stance legs' reference torques, then the loop, one file."""
    generated = generate_c(functions, "reference").decode()
    macros = {
        "NU": motors,
        "REFERENCE_0": functions[0].name(),
        "REFERENCE_1": functions[1].name(),
        "REFERENCE_ARGS": max(f.sz_arg() for f in functions),
        "REFERENCE_RESULTS": max(f.sz_res() for f in functions),
        "REFERENCE_IW": max(f.sz_iw() for f in functions),
        "REFERENCE_W": max(f.sz_w() for f in functions),
    }
    defines = "".join(f"#define {name} {value}\n" for name, value in macros.items())
    return (generated + "\n" + defines + _SOURCE.read_text()).encode()


class CompiledBlocks:
    """The compiled :meth:`MujocoBackend._block` loop of one backend.

    It holds the backend's constants (geoms, sites, actuator orders, limits, settings) and its
    ground; the backend's changing state is passed in and out at every :meth:`advance`."""

    def __init__(self, library: Path, backend: MujocoBackend):
        motors = len(backend._limits)
        state_type, config_type, self._event_type = _structures(motors)
        self._function = ctypes.CDLL(str(library)).advance_blocks
        self._function.restype = ctypes.c_int
        self._state = state_type()
        self._config = config = config_type()
        self._events = (self._event_type * 64)()
        self._held = np.zeros(motors)
        settings = backend.settings
        config.floor = backend._floor
        config.foot_geoms[:] = [int(g) for g in backend._foot_geoms]
        config.foot_sites[:] = [int(s) for s in backend._foot_sites]
        config.steps_per_sample = backend._steps_per_sample
        clock = backend.sample_clock
        config.resample_at_impact = int(bool(clock is not None and clock.resample_at_impact))
        dofs = np.arange(backend.model.nv)[
            backend._actuated_dofs
        ]  # (the backend's: a slice or not)
        config.actuated_dofs[:] = [int(d) for d in dofs]
        for stance, order in enumerate(backend._orders):
            config.orders[stance][:] = [int(i) for i in order]
            low, high = backend._stance_limits[stance]
            config.stance_low[stance][:] = [float(v) for v in low]
            config.stance_high[stance][:] = [float(v) for v in high]
        config.reach_m = settings.contact_distance_m
        config.slip_speed_mps = settings.slip_speed_mps
        config.min_swing_s = settings.min_swing_s
        config.timestep_s = settings.timestep_s
        self.set_ground(backend._field)

    @classmethod
    def build(cls, backend: MujocoBackend) -> CompiledBlocks | None:
        """The compiled loop of ``backend``, or None where it cannot be compiled (no compiler,
        no MuJoCo headers in the wheel, compilation switched off)."""
        include, libraries = _MUJOCO / "include", sorted(_MUJOCO.glob("libmujoco.so*"))
        if not (include / "mujoco" / "mujoco.h").is_file() or not libraries:
            if not _missing_warned:
                _missing_warned.append(True)
                warnings.warn(
                    f"the mujoco package at {_MUJOCO} ships no headers or no libmujoco: the "
                    "MuJoCo backend's blocks run in Python (slower)",
                    RuntimeWarning,
                    stacklevel=3,
                )
            return None
        functions = [
            with_dense_outputs(backend._reference.expressions[leg])
            for leg in backend.biped.leg_names
        ]
        link = (
            f"-I{include}",
            f"-L{_MUJOCO}",
            f"-l:{libraries[0].name}",
            f"-Wl,-rpath,{_MUJOCO}",
        )
        name = f"{backend.biped.mjmodel_name}_mujoco_blocks"
        library = compile_source(_source(functions, len(backend._limits)), name, link)
        return None if library is None else cls(library, backend)

    def set_ground(self, field) -> None:
        """The friction field's patches and default mu, as the C reads them."""
        self._config.patches = len(field.patches)
        self._config.default_mu = float(field.default_mu)
        bounds = np.array([list(patch) for patch in field.patches], dtype=float).reshape(-1)
        self._point_at(bounds if bounds.size else np.zeros(3))

    def _point_at(self, bounds: np.ndarray) -> None:
        self._patch_bounds = np.ascontiguousarray(bounds, dtype=float)
        self._config.patch_bounds = self._patch_bounds.ctypes.data_as(
            ctypes.POINTER(ctypes.c_double)
        )

    def advance(self, backend: MujocoBackend, held: np.ndarray, steps: int, report) -> bool:
        """``steps`` mj_steps in blocks, ``held`` per motor under a sample clock (in stance order
        without one); the report gains the steps and events. False at a non-finite state (the
        backend's state is then where it stopped)."""
        capacity = 4 * (steps // max(1, backend._steps_per_sample) + 2)
        if capacity > len(self._events):  # at most two contact and two mode edges a block
            self._events = (self._event_type * capacity)()
        self._held[:] = held
        self._pack(backend)
        parameters = np.ascontiguousarray(backend._reference.parameters, dtype=float)
        failed = self._function(
            ctypes.c_void_p(backend.model._address),
            ctypes.c_void_p(backend.data._address),
            ctypes.byref(self._config),
            ctypes.byref(self._state),
            self._held.ctypes.data_as(ctypes.c_void_p),
            parameters.ctypes.data_as(ctypes.c_void_p),
            ctypes.c_int(steps),
            self._events,
            ctypes.c_int(len(self._events)),
        )
        self._unpack(backend, report)
        return not failed

    def _pack(self, backend: MujocoBackend) -> None:
        state = self._state
        state.stance = backend._stance
        state.contact[:] = [int(c) for c in backend._contact]
        state.modes[:] = [MODES.index(m) for m in backend._modes]
        state.since_sample = -1 if backend._since_sample is None else backend._since_sample
        state.torque_stance = -1 if backend._torque_stance is None else backend._torque_stance
        state.left_ground_s[:] = backend._left_ground_s.tolist()
        state.forces[:] = backend._forces.ravel().tolist()
        state.reference_motor[:] = backend._reference_motor.tolist()
        state.reference_raw[:] = backend._reference_raw.tolist()
        state.totals[:] = [backend._totals[key] for key in TOTALS]

    def _unpack(self, backend: MujocoBackend, report) -> None:
        state = self._state
        backend._stance = state.stance
        backend._contact = [bool(c) for c in state.contact]
        backend._modes = [MODES[m] for m in state.modes]
        backend._since_sample = None if state.since_sample < 0 else state.since_sample
        backend._torque_stance = None if state.torque_stance < 0 else state.torque_stance
        backend._left_ground_s = np.array(state.left_ground_s[:])
        backend._forces = np.array(state.forces[:]).reshape(2, 2)
        backend._reference_motor = np.array(state.reference_motor[:])
        backend._reference_raw = np.array(state.reference_raw[:])
        backend._totals = dict(zip(TOTALS, state.totals[:], strict=True))
        legs = backend.biped.leg_names
        report.steps += state.steps
        for event in self._events[: state.events]:
            leg = legs[event.foot]
            if event.kind == _MODE_EDGE:
                edge = f"{MODES[event.before]}->{MODES[event.after]}:{leg}"
            else:
                edge = f"{_CONTACT_EDGES[event.kind]}:{leg}"
            report.events.append({"time": event.time, "edge": edge})


#: The C's event kinds: contact edges by their names, then a mode edge.
_CONTACT_EDGES = ("touchdown", "contact", "liftoff")
_MODE_EDGE = 3
