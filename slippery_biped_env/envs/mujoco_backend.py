"""MuJoCo's soft contact behind the backend interface (``physics="mujoco"``): the sim-to-sim check.

The same MJCF as the exact simulator (``model/amber3m/amber3m.xml``): the joints make it planar
(root x, root z, pitch, four hinges), and each shin carries a 1 cm contact sphere whose lowest
point is the point foot. MuJoCo solves contact as a soft, convex optimisation problem rather than
the rigid complementarity of the hybrid simulator, so the two agree only as far as the solver
settings make MuJoCo's contact stiff and its friction sticky. The settings, and why:

* ``timestep`` 0.5 ms: the model's own; the reference controllers run at 1-2 kHz on the robot,
  and the stiff contact below needs a time constant of at least two steps.
* ``integrator`` ``implicitfast``: semi-implicit Euler, MuJoCo's choice for contact (RK4, the
  model's default for smooth flight, costs 4x); it allows ``mj_step1``/``mj_step2``, so the
  controller acts on the state whose contacts were just found.
* ``cone`` ``elliptic``: Coulomb's cone is a disc; the pyramidal default approximates it by
  facets and lets forces outside it.
* ``impratio`` 50: the friction rows weigh 50x more than the normal ones in the solver's
  regulariser, so a "sticking" foot creeps far less (from cm/s at 1 to mm/s).
* ``noslip_iterations`` 20: a post-pass without softness on the friction rows, which removes most
  of the creep that remains.
* foot ``solref`` (0.001, 1): a 1 ms time constant (two steps: the stiffest that is stable),
  critically damped: about 0.2 mm penetration under the robot's weight, no bounce.
* foot ``solimp`` (0.95, 0.99, 0.001): impedance near 1 from the first millimetre, a hard contact.
* foot ``condim`` 3: sliding friction only (a point foot has no torsional or rolling friction).
* floor friction 0: MuJoCo takes the larger coefficient of the two geoms, so the foot's counts.
* foot ``margin`` = ``gap`` = 1 mm: contacts within 1 mm are reported but exert no force, so a
  foot that hovers (below) a fraction of a millimetre above the floor still counts as in contact.

Friction: at the start of every block of steps (below) each foot geom's sliding coefficient is
set to the friction field's mu under that foot (patches included), so a foot crossing a patch
boundary meets its mu within one block (0.5 ms continuous, one sample period sampled).

Control: the reference controller (PD or IO on the gait's virtual constraints) is computed from
the *same* CasADi expression as inside the hybrid simulator
(:class:`~slippery_biped_env.control.reference.ReferenceTorque`), IO inverting the stance foot's
stick dynamics, or its slip dynamics while the stance foot slides, or its flight dynamics while
it is in the air; the held residual is added and the sum saturated at +-40 N m. Continuous
control (no sample clock) evaluates it at every ``mj_step``, the residual held in stance order.
Under a :class:`~slippery_biped_env.hybrid.sampling.SampleClock` (the env's ``reference_rate``)
it is evaluated at the clock's samples only, every sample period from the start and from every
step's touchdown as in the hybrid simulator, and ``data.ctrl`` holds each motor's torque, residual
included, in between (a new action takes effect at once): the two backends then run the same
sampled controller.

Blocks: the backend's Python runs once per block of ``mj_step``s in which the input is held: a
single step under continuous control, a whole sample interval under a sample clock (two steps at
v2's 1 kHz, taken by one ``mj_step(nstep=...)``). The contacts, modes and touchdowns below are
read at each block's start, where the controller samples, and the running totals take each
block's power at its start over its length (the rectangle rule); continuous control, one step a
block, is therefore what it always was, and a sampled controller's bookkeeping has the sample
period's resolution (1 ms in v2, the rate its controller acts at) for twice the speed. All the
blocks of a control period run in one compiled call (:mod:`.mujoco_loop`,
built with the system's C compiler against the MuJoCo library of the ``mujoco`` wheel), which
computes what :meth:`MujocoBackend._block` computes, operation for operation;
``compiled_blocks=False`` keeps the Python blocks, the reference implementation it is tested
against.

Hovering: MuJoCo's convex contact model couples the normal and tangential velocities of a
sliding contact (its friction cone is imposed on velocities, as in Anitescu's relaxation), so a
foot that slides at speed v separates from the floor at about mu v. On lubricated ground a sliding
stance foot therefore skims in and out of contact every few milliseconds, a fraction of a
millimetre up; the rigid model keeps it on the ground. The contact margin and the minimum swing
time below keep this from being read as liftoffs and steps.

What the env reports:

* contact: a foot is in contact when MuJoCo reports a contact of its sphere with the floor; the
  stance foot is the last foot to touch down (a touchdown of the swing foot makes it the stance
  foot: that is a step). A touchdown of the swing foot counts only after it has been off the
  ground for ``min_swing_s`` (0.1 s, the minimum of :mod:`..hybrid.steps`), so that the old
  stance foot scuffing the ground as it lifts is not a step back;
* per-foot mode: ``flight`` without contact, ``slip`` when the foot's horizontal speed exceeds
  ``slip_speed_mps`` (5 mm/s, above the solver's creep), otherwise ``stick``; the domain is the
  stance foot's mode, or ``double`` when both feet are in contact;
* contact forces: MuJoCo's contact force on each foot in world (x, z);
* work: motor work and W+ from actuator power ``u qd`` at every block's start; friction work
  from ``|lambda_x xd_foot|`` of the feet in contact; slip distance from ``|xd_foot|`` of the feet
  in contact and sliding (creep below the threshold is not counted);
* ``impact_loss``: NaN after the start. A soft contact has no impact instant: the energy a
  touchdown costs is dissipated over a few milliseconds by the contact's damping, mixed with
  friction work and motor work, and cannot be separated from them. The start itself is the exact
  rigid impact (the hybrid simulator's impact law under the episode's mu, so that both backends
  start from the same post-impact state), and its loss is reported;
* faults: ``non_finite`` when the state leaves the finite numbers or MuJoCo warns of a bad
  acceleration; MuJoCo has no Painleve, Zeno or inconsistent contacts.

## Sim-to-sim comparison

The table (slip per step, falls, speed and MCOT+ of both reference gaits under PD and IO, mu
from 0.05 to 1) with where the backends agree and why they differ is in
``slippery_biped_env/envs/README.md``, produced by ``benchmarks/sim_to_sim.py``.
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from slippery_biped_env.control.reference import ReferenceTorque
from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.envs.backend import PeriodReport, PhysicsBackend, Snapshot
from slippery_biped_env.envs.hybrid_backend import HybridBackend
from slippery_biped_env.envs.mujoco_loop import TOTALS, CompiledBlocks
from slippery_biped_env.hybrid import FrictionField
from slippery_biped_env.hybrid.controller import Controller
from slippery_biped_env.hybrid.sampling import SampleClock
from slippery_biped_env.hybrid.steps import MIN_STEP_DURATION_S

__all__ = ["MujocoBackend", "SolverSettings"]


class SolverSettings:
    """MuJoCo's solver settings of the backend (see the module docstring for the reasons)."""

    timestep_s = 5e-4
    impratio = 50.0
    noslip_iterations = 20
    foot_solref = (0.001, 1.0)  # (time constant s, damping ratio)
    foot_solimp = (0.95, 0.99, 0.001, 0.5, 2.0)
    #: m/s: above this horizontal speed a foot in contact slides, below it sticks (creep).
    slip_speed_mps = 5e-3
    #: s a swing foot must have been in the air before its touchdown is a step: the shortest time
    #: between steps of :mod:`..hybrid.steps`, timed in the air because soft contact has no
    #: impact event to time it from.
    min_swing_s = MIN_STEP_DURATION_S
    #: m: a foot within this distance of the floor is in contact (see "hovering" above).
    contact_distance_m = 1e-3


class MujocoBackend:
    """MuJoCo's soft contact as a :class:`~slippery_biped_env.envs.backend.PhysicsBackend`."""

    def __init__(
        self,
        biped: BipedDynamics,
        controller: Controller,
        *,
        settings: SolverSettings | None = None,
        sample_clock: SampleClock | None = None,
        compiled_blocks: bool | None = None,
    ):
        """``compiled_blocks``: run the blocks in compiled code (:mod:`.mujoco_loop`; the same
        numbers, several times faster). None (the default) uses it wherever it can be built;
        False keeps the Python blocks; True asks for it, and is an error where it cannot be
        built."""
        self.biped = biped
        self.settings = settings = settings or SolverSettings()
        self.sample_clock = sample_clock
        #: mj_steps per sample of a sampled controller (0: continuous, a sample every mj_step).
        self._steps_per_sample = 0
        if sample_clock is not None:
            steps = sample_clock.period_s / settings.timestep_s
            if round(steps) < 1 or abs(steps - round(steps)) > 1e-9 * steps:
                raise ValueError(
                    f"the sample period ({sample_clock.period_s:g} s) must be a whole number of "
                    f"MuJoCo timesteps ({settings.timestep_s:g} s)"
                )
            self._steps_per_sample = round(steps)
        model = copy.deepcopy(biped.mjmodel)
        model.opt.timestep = settings.timestep_s
        model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        model.opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        model.opt.impratio = settings.impratio
        model.opt.noslip_iterations = settings.noslip_iterations
        self._floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self._foot_geoms = np.array(
            [
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_foot")
                for leg in biped.leg_names
            ]
        )
        self._foot_sites = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot")
            for leg in biped.leg_names
        ]
        if self._floor < 0 or (self._foot_geoms < 0).any() or min(self._foot_sites) < 0:
            raise ValueError(
                "the MuJoCo backend needs a 'floor' geom and '<leg>_foot' geoms and sites"
            )
        model.geom_friction[self._floor] = 0.0
        for geom in self._foot_geoms:
            model.geom_condim[geom] = 3
            model.geom_solref[geom] = settings.foot_solref
            model.geom_solimp[geom] = settings.foot_solimp
            # Contacts within the margin are reported but, with gap = margin, exert no force:
            # they let a foot that hovers a fraction of a millimetre count as in contact.
            model.geom_margin[geom] = model.geom_gap[geom] = settings.contact_distance_m
        self.model, self.data = model, mujoco.MjData(model)
        #: Foot index of each foot geom, and each stance foot's actuator order (stance order).
        self._foot_of_geom = {int(geom): foot for foot, geom in enumerate(self._foot_geoms)}
        self._orders = [biped.labellings[leg].actuator_order for leg in biped.leg_names]
        self._timestep_s = settings.timestep_s
        #: MuJoCo's count of bad accelerations (a live view into ``data``).
        self._bad_qacc = self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC]
        #: Velocity index of each actuator's joint (MuJoCo actuator order), a slice if they are
        #: consecutive (reading one is cheaper).
        dofs = model.jnt_dofadr[model.actuator_trnid[:, 0]]
        consecutive = (np.diff(dofs) == 1).all()
        self._actuated_dofs = slice(int(dofs[0]), int(dofs[-1]) + 1) if consecutive else dofs
        self._substeps_per_s = 1.0 / settings.timestep_s
        self._reference = ReferenceTorque(biped, controller, controller.default_parameters())
        # the exact impact law, for starts (no controller acts at the impact instant itself)
        self._starter = HybridBackend(biped, controller)
        self._blocks: CompiledBlocks | None = None
        self._set_field(FrictionField(1.0))
        self._limits = biped.torque_limits
        #: (low, high) torque limits of each stance foot's actuators in its stance order, N m.
        self._stance_limits = [(self._limits[o, 0], self._limits[o, 1]) for o in self._orders]
        self._velocity = np.zeros(6)
        self._force = np.zeros(6)
        self._begin(np.zeros(biped.n), np.zeros(biped.n), biped.leg_names[0])
        if compiled_blocks is not False:
            self._blocks = CompiledBlocks.build(self)
            if self._blocks is None and compiled_blocks:
                raise RuntimeError(
                    "the compiled blocks cannot be built here (no C compiler, no MuJoCo headers"
                    " in the mujoco package, or SLIPPERY_BIPED_COMPILE=0)"
                )

    # ----------------------------------------------------------------- accessors

    @property
    def controller_parameters(self) -> np.ndarray:
        return self._reference.parameters.copy()

    @controller_parameters.setter
    def controller_parameters(self, values: np.ndarray) -> None:
        self._reference.set_parameters(values)

    @property
    def q(self) -> np.ndarray:
        return self.data.qpos.copy()

    @property
    def qd(self) -> np.ndarray:
        return self.data.qvel.copy()

    @property
    def stance_leg(self) -> str:
        return self.biped.leg_names[self._stance]

    def foot_position(self, leg: str) -> np.ndarray:
        return self.biped.evaluate(self.q, self.qd).feet[leg].position

    # ----------------------------------------------------------------- the interface

    def set_ground(self, field: FrictionField) -> None:
        self._set_field(field)
        self._starter.set_ground(field)

    def start_at_touchdown(
        self, q: np.ndarray, qd_minus: np.ndarray, stance_leg: str
    ) -> PeriodReport:
        report = self._starter.start_at_touchdown(q, qd_minus, stance_leg)
        starter = self._starter
        self._begin(starter.q, starter.qd, starter.stance_leg)
        return report

    def advance(self, duration_s: float, held_input: np.ndarray) -> PeriodReport:
        if not (math.isfinite(duration_s) and duration_s >= 0):
            raise ValueError(f"duration must be a non-negative number of seconds, not {duration_s}")
        held = np.asarray(held_input, dtype=float)
        if self._steps_per_sample:  # a sampled controller holds the residual per motor
            per_motor = np.empty_like(held)
            per_motor[self.biped.labellings[self.stance_leg].actuator_order] = held
            held = per_motor
            # The new action takes effect at once, on the reference sample being held; the
            # clock runs on across control periods, as in the hybrid simulator.
            limits = self._limits
            self.data.ctrl[:] = np.clip(self._reference_raw + held, limits[:, 0], limits[:, 1])
        report = PeriodReport(impact_loss=math.nan)
        before = dict(self._totals)
        steps_left = max(1, round(duration_s * self._substeps_per_s))
        if self._blocks is not None:
            finished = self._blocks.advance(self, held, steps_left, report)
        else:
            finished = self._python_blocks(held, report, steps_left)
        if not finished:
            report.termination = "non_finite"
            report.termination_detail = (
                f"non_finite at t = {self.data.time:.6f} s: MuJoCo's state or acceleration "
                "left the finite numbers"
            )
        for key in TOTALS:
            setattr(report, key, self._totals[key] - before[key])
        return report

    def get_state(self) -> dict[str, Any]:
        """MuJoCo's integration state (``mj_getState``: time, qpos, qvel, controls, the
        solver's warm start) and this backend's own bookkeeping: contacts, modes, the stance
        foot, the sample clock, the running totals and the ground."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.empty(mujoco.mj_stateSize(self.model, spec))
        mujoco.mj_getState(self.model, self.data, physics, spec)
        return {
            "mujoco": physics,
            "stance": self._stance,
            "contact": list(self._contact),
            "left_ground_s": self._left_ground_s.copy(),
            "modes": list(self._modes),
            "forces": self._forces.copy(),
            "torque_stance": self._torque_stance,
            "reference_motor": self._reference_motor.copy(),
            "reference_raw": self._reference_raw.copy(),
            "since_sample": self._since_sample,
            "totals": dict(self._totals),
            "field": self._field,
            "parameters": self._reference.parameters.copy(),
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from :meth:`get_state` (of this or an identical backend) bit for bit."""
        spec = mujoco.mjtState.mjSTATE_INTEGRATION
        physics = np.asarray(state["mujoco"], dtype=float)
        if physics.shape != (mujoco.mj_stateSize(self.model, spec),):
            raise ValueError("the state belongs to a MuJoCo backend of another model")
        mujoco.mj_setState(self.model, self.data, physics, spec)
        mujoco.mj_forward(self.model, self.data)  # derived quantities of the restored state
        self._stance = int(state["stance"])
        self._contact = [bool(flag) for flag in state["contact"]]
        self._left_ground_s = state["left_ground_s"].copy()
        self._modes = list(state["modes"])
        self._forces = state["forces"].copy()
        self._torque_stance: int | None = state["torque_stance"]
        self._reference_motor = state["reference_motor"].copy()
        self._reference_raw = state["reference_raw"].copy()
        self._since_sample: int | None = state["since_sample"]
        self._totals = dict(state["totals"])
        self.set_ground(state["field"])
        self._reference.set_parameters(state["parameters"])

    def snapshot(self) -> Snapshot:
        stance, other = self._stance, 1 - self._stance
        modes = (self._modes[stance], self._modes[other])
        domain = "double" if all(self._contact) else modes[0]
        return Snapshot(
            q=self.q,
            qd=self.qd,
            qdd=self.data.qacc.copy(),
            stance_leg=self.stance_leg,
            domain=domain,
            foot_modes=modes,
            mu=self._field.mu_at(float(self.data.site_xpos[self._foot_sites[stance], 0])),
            contact_forces=self._forces[[stance, other]].copy(),
            torque=self._applied_torque(),
            reference_torque=self._reference_torque(),
            totals={**self._totals, "impact_loss": math.nan},
        )

    # ----------------------------------------------------------------- internals

    def _begin(self, q: np.ndarray, qd: np.ndarray, stance_leg: str) -> None:
        data = self.data
        mujoco.mj_resetData(self.model, data)
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(self.model, data)
        self._stance = self.biped.leg_names.index(stance_leg)
        self._contact = [True, True]  # the landing foot down, the other just leaving
        self._left_ground_s = np.zeros(2)  # when each foot last left the ground
        self._modes = ["stick", "stick"]
        self._forces = np.zeros((2, 2))
        self._torque_stance = None  # the stance foot of the last mj_step
        self._reference_motor = np.zeros(len(self._limits))  # the last sample, per motor
        self._reference_raw = np.zeros(len(self._limits))  # ... before saturation
        self._since_sample = None  # mj_steps since the last sample (None: at the start)
        self._totals = dict.fromkeys(TOTALS, 0.0)
        self._read_contacts(report=None)

    def _set_field(self, field: FrictionField) -> None:
        """The ground from now on. Without patches the friction under the feet never changes,
        so it is set here once rather than before every ``mj_step``."""
        self._field = field
        if not field.patches:
            self.model.geom_friction[self._foot_geoms, 0] = field.mu_at(0.0)
        if self._blocks is not None:
            self._blocks.set_ground(field)

    def _applied_torque(self) -> np.ndarray:
        """The torques of the last ``mj_step`` in its stance order (N m; zero before the first):
        ``data.ctrl`` changes only at samples and new actions, so it is read here, not at every
        step."""
        if self._torque_stance is None:
            return np.zeros(len(self._limits))
        return self.data.ctrl[self._orders[self._torque_stance]]

    def _reference_torque(self) -> np.ndarray:
        """The reference part of :meth:`_applied_torque` (its last sample, saturated)."""
        if self._torque_stance is None:
            return np.zeros(len(self._limits))
        return self._reference_motor[self._orders[self._torque_stance]]

    def _python_blocks(self, held: np.ndarray, report: PeriodReport, steps_left: int) -> bool:
        """:meth:`_block` until ``steps_left`` mj_steps are taken; False at a non-finite state.
        (The reference implementation of :mod:`.mujoco_loop`.)"""
        while steps_left > 0:
            taken = self._block(held, report, steps_left)
            if not taken:
                return False
            steps_left -= taken
        return True

    def _block(self, held: np.ndarray, report: PeriodReport, steps_left: int) -> int:
        """A block of ``mj_step``s with the input held (see the module docstring): one step when
        continuous, else to the next sample instant (at most ``steps_left``), with the controller
        and the bookkeeping at its start. The steps taken; 0 on a non-finite state. ``held`` is
        in stance order when continuous, per motor when sampled.

        This is the backend's inner loop, so it does in Python only what changes from block to
        block (see :meth:`_set_field`, :meth:`_applied_torque`)."""
        model, data = self.model, self.data
        if self._field.patches:  # the friction under each foot
            for foot, geom in enumerate(self._foot_geoms):
                model.geom_friction[geom, 0] = self._field.mu_at(
                    float(data.site_xpos[self._foot_sites[foot], 0])
                )
        mujoco.mj_step1(model, data)  # kinematics and collisions at the current state
        stance_before = self._stance
        foot_speed = self._read_contacts(report)
        stance = self._stance
        order = self._orders[stance]
        clock = self.sample_clock
        since = self._since_sample
        sample = (
            clock is None
            or since is None
            or since >= self._steps_per_sample
            or (clock.resample_at_impact and stance != stance_before)
        )
        if sample:
            leg = self.biped.leg_names[stance]
            mode = self._modes[stance]
            mu = float(model.geom_friction[self._foot_geoms[stance], 0])
            sigma = 1.0 if foot_speed[stance] >= 0 else -1.0
            reference = self._reference(leg, data.qpos, data.qvel, mu, mode, sigma)
            low, high = self._stance_limits[stance]
            self._reference_motor[order] = np.minimum(np.maximum(reference, low), high)
            self._reference_raw[order] = reference
            stance_held = held if clock is None else held[order]
            data.ctrl[order] = np.minimum(np.maximum(reference + stance_held, low), high)
            since = 0
        assert since is not None  # (None only before the first sample, which it forces)
        steps = 1 if clock is None else min(self._steps_per_sample - since, steps_left)
        self._since_sample = since + steps
        self._torque_stance = stance
        joint_velocity = data.qvel[self._actuated_dofs].tolist()  # (before the step moves it)
        mujoco.mj_step2(model, data)
        if steps > 1:  # the rest of the sample interval, the input held
            mujoco.mj_step(model, data, nstep=steps - 1)
        # (A sum is NaN or infinite when an entry is, and stays finite for any state MuJoCo
        # itself accepts, whose entries are below 1e10; summed in Python, it is one call.)
        if not math.isfinite(sum(data.qpos.tolist()) + sum(data.qvel.tolist())):
            return 0
        if self._bad_qacc.number > 0:
            return 0
        dt = self._timestep_s * steps  # s, the block's length
        motor_power = positive_power = 0.0  # W, summed over the motors in order
        for torque, velocity in zip(data.ctrl.tolist(), joint_velocity, strict=True):
            motor_power += torque * velocity
            positive_power += max(torque * velocity, 0.0)
        totals = self._totals
        totals["motor_work"] += motor_power * dt
        totals["positive_work"] += positive_power * dt
        if data.ncon:
            forces = self._contact_forces()
            for foot in range(2):
                if self._contact[foot]:
                    totals["friction_work"] += abs(forces[foot][0] * foot_speed[foot]) * dt
                    if self._modes[foot] == "slip":
                        totals["slip_distance"] += abs(foot_speed[foot]) * dt
            self._forces = np.array(forces)
        elif self._forces.any():
            self._forces = np.zeros((2, 2))
        return steps

    def _read_contacts(self, report: PeriodReport | None) -> list[float]:
        """Contact flags, modes and the stance foot from the current collisions; returns each
        foot's horizontal velocity (m/s)."""
        model, data = self.model, self.data
        contact = [False, False]
        if data.ncon:
            found = data.contact
            first, second, distance = found.geom1, found.geom2, found.dist
            floor, feet, reach = self._floor, self._foot_of_geom, self.settings.contact_distance_m
            for i in range(data.ncon):
                a, b = int(first[i]), int(second[i])
                if floor in (a, b) and distance[i] <= reach:
                    for geom in (a, b):
                        if geom in feet:
                            contact[feet[geom]] = True
        speed = []
        for site in self._foot_sites:
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, self._velocity, 0)
            speed.append(float(self._velocity[3]))
        if contact != self._contact:
            self._contact_edges(contact, float(data.time), report)
        slip_speed = self.settings.slip_speed_mps
        for foot in range(2):
            if not contact[foot]:
                mode = "flight"
            elif abs(speed[foot]) > slip_speed:
                mode = "slip"
            else:
                mode = "stick"
            before = self._modes[foot]
            if mode != before:
                if report is not None and "flight" not in (mode, before):
                    legs = self.biped.leg_names
                    report.events.append(
                        {"time": float(data.time), "edge": f"{before}->{mode}:{legs[foot]}"}
                    )
                self._modes[foot] = mode
        return speed

    def _contact_edges(self, contact: list[bool], time: float, report: PeriodReport | None) -> None:
        """Touchdowns (a step, once the swing foot has been up ``min_swing_s``), other contacts
        and liftoffs, as the contact flags change to ``contact``."""
        legs = self.biped.leg_names
        for foot in range(2):
            if contact[foot] and not self._contact[foot] and report is not None:
                swung = time - self._left_ground_s[foot] >= self.settings.min_swing_s
                if foot != self._stance and swung:
                    report.steps += 1
                    report.events.append({"time": time, "edge": f"touchdown:{legs[foot]}"})
                    self._stance = foot
                else:
                    report.events.append({"time": time, "edge": f"contact:{legs[foot]}"})
            elif self._contact[foot] and not contact[foot]:
                self._left_ground_s[foot] = time
                if report is not None:
                    report.events.append({"time": time, "edge": f"liftoff:{legs[foot]}"})
        self._contact = contact

    def _contact_forces(self) -> list[list[float]]:
        """(lambda_x, lambda_z) on each foot from the floor, world frame, N (plain floats: two
        components of two feet are cheaper in Python than in numpy)."""
        model, data = self.model, self.data
        forces = [[0.0, 0.0], [0.0, 0.0]]
        found = data.contact
        first, second, frames = found.geom1, found.geom2, found.frame
        floor, force = self._floor, self._force
        for i in range(data.ncon):
            a, b = int(first[i]), int(second[i])
            if floor not in (a, b):
                continue
            foot = self._foot_of_geom.get(b if a == floor else a)
            if foot is None:
                continue
            mujoco.mj_contactForce(model, data, i, force)
            # The force on geom2 from geom1 in the contact frame, whose rows (normal, tangents)
            # are frame[0:3], frame[3:6], frame[6:9]: world = frame^T force.
            frame, (normal, tangent, binormal) = frames[i].tolist(), force[:3].tolist()
            x = frame[0] * normal + frame[3] * tangent + frame[6] * binormal
            z = frame[2] * normal + frame[5] * tangent + frame[8] * binormal
            if a != floor:
                x, z = -x, -z
            forces[foot][0] += x
            forces[foot][1] += z
        return forces


if TYPE_CHECKING:  # the backend seam: the type checker holds this class to the Protocol
    _BACKEND: type[PhysicsBackend] = MujocoBackend
