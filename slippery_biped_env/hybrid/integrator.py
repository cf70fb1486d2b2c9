"""Compiled closed-loop integrators of each contact domain, with their guard functions.

For every stance leg and contact domain (stick, slip, flight) this module builds, as CasADi
functions compiled together into one C library:

* ``step``: one Dormand-Prince 5(4) step of length ``h`` of the closed-loop dynamics, with the
  guards at its end and an estimate of its local error. The event locator root-finds on ``h``.
* ``integrate``: ``substeps`` such steps in one call (a compiled loop, ``mapaccum``), returning
  every intermediate state, guard vector and error estimate, so Python runs once per control
  period, not once per Runge-Kutta stage, and sees a sign change of any guard wherever it happens.
* ``observe``: torques, contact force, guards and accelerations at one state.

Dormand-Prince rather than classical RK4: its embedded fourth-order solution gives a local error
estimate for free, which the simulator uses to shrink the step where the dynamics stiffen (contact
forces grow without bound on the approach to a Painleve singularity, for instance), and its last
stage is the first stage of the next step (FSAL), which also yields the guards at the step's end.
Six right-hand-side evaluations per step, each a call of one compiled function.

The integrated state is ``(q, qd, w)`` in MuJoCo dof order, where ``w`` are running integrals that
the energy accounting needs: motor work, positive motor work, friction work
``int mu lambda_z |xd_s| dt``, slip distance ``int |xd_s| dt`` and ``int u^T u dt``. Integrating
them with the same scheme as the state makes the energy balance hold to integration accuracy.

Every guard is positive inside its domain and crosses zero at the event.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from slippery_biped_env.dynamics import BipedDynamics, CompiledFunction
from slippery_biped_env.hybrid.contact import domain_dynamics, double_support_dynamics
from slippery_biped_env.hybrid.controller import ControlContext, Controller
from slippery_biped_env.hybrid.domains import Domain
from slippery_biped_env.hybrid.guards import ENTRY_STRICT, GUARDS, Guard, GuardSlot
from slippery_biped_env.metrics import positive_power

__all__ = [
    "ACCOUNTS",
    "ANALYSIS_TOLERANCE",
    "DEFAULT_TOLERANCE",
    "DomainFunctions",
    "build_domain_functions",
]

#: The local error allowed per step by default, relative to ``1 + |x_i|``: the simulator's, with
#: which its physics is tested (event times to 1e-9 s, energy balanced to round-off). The env
#: trades a looser one for speed (``envs.hybrid_backend.TOLERANCE``); a Poincare analysis, whose
#: multipliers are finite differences of whole steps, takes a tighter one.
DEFAULT_TOLERANCE = 1e-9
#: The tolerance of a stability analysis (:func:`..gait.poincare.analyse_gait`).
ANALYSIS_TOLERANCE = 1e-11

#: Running integrals appended to (q, qd), in this order (J, J, J, m, N^2 m^2 s).
ACCOUNTS = ("motor_work", "positive_work", "friction_work", "slip_distance", "torque_squared")

#: Representative domain of each kind (slip is built once with sigma as an input, double support
#: once with each foot's mode as an input).
_KIND_DOMAIN = {
    "stick": Domain.STICK,
    "slip": Domain.SLIP_FORWARD,
    "flight": Domain.FLIGHT,
    "double": Domain.DOUBLE,
}
#: Inputs after the state, by name; double support takes one mu, mode and boundary per foot.
INPUT_NAMES = ("v", "mu", "sigma", "p", "x_b")
DOUBLE_INPUT_NAMES = ("v", "mu", "contact", "stick", "sigma", "p", "x_b")
#: Outputs of every ``observe`` function, in order (read by name through the bindings).
OBSERVE_OUTPUTS = (
    "torque",
    "reference_torque",
    "contact_forces",
    "guards",
    "qdd",
    "feet_acceleration",
)


@dataclass
class DomainFunctions:
    """The compiled functions of one (stance leg, domain kind).

    Inputs of all three, after the state: held input v (stance order, N m), mu, sigma, controller
    parameters, the patch boundary ahead x_b (m); ``step`` and ``integrate`` then take the step
    length h (s) and the error tolerance.

    * ``step(x, v, mu, sigma, p, x_b, h, tol) -> (x_next, guards_next, error)``
    * ``integrate(x, v, mu, sigma, p, x_b, h, tol) -> (states nx x N, guards ng x N, errors 1 x N)``
    * ``observe(x, v, mu, sigma, p, x_b) -> (torque, reference_torque, contact_forces, guards,
      qdd, feet_acceleration)``, torques in stance order and after saturation, the contact forces
      (lambda_x, lambda_z) of the stance foot then the other foot (zero where a foot is not in
      contact), each foot's acceleration ``J qdd + Jdot qd`` as (x, z), stance foot first.

    The double-support functions take ``(x, v, mu, contact, stick, sigma, p, x_b, ...)`` with two
    entries (stance foot, other foot) in each of ``mu``, ``contact`` (1 on the ground, 0 in the
    air: for solving candidate modes), ``stick`` (1 sticking, 0 slipping), ``sigma`` and ``x_b``.
    Every input and output is reachable by name (``function.arg.mu``, ``.res.guards``).

    ``rhs``, ``core`` and ``observation`` are the symbolic pieces the compiled functions are
    made of (the right-hand side with its guards, one Dormand-Prince step from ``(x, f(x))``,
    and ``observe``), kept to compose further compiled functions from the same arithmetic
    (:mod:`.sample_chain`).
    """

    stance_leg: str
    kind: str
    step: CompiledFunction
    integrate: CompiledFunction
    observe: CompiledFunction
    rhs: ca.Function
    core: ca.Function
    observation: ca.Function

    @property
    def guards(self) -> tuple[GuardSlot, ...]:
        """What each entry of the guard outputs watches (:data:`.guards.GUARDS`)."""
        return GUARDS[self.kind]

    @property
    def entry_strict(self) -> np.ndarray:
        return ENTRY_STRICT[self.kind]


def build_domain_functions(
    biped: BipedDynamics,
    controller: Controller,
    substeps: int,
    *,
    compile: bool = True,
) -> dict[tuple[str, str], DomainFunctions]:
    """Compiled functions for every (stance leg, domain kind), keyed by that pair."""
    n, m = biped.n, biped.tree.actuation.shape[1]
    nx = 2 * n + len(ACCOUNTS)
    x = ca.SX.sym("x", nx)
    held = ca.SX.sym("v", m)
    params = ca.SX.sym("p", controller.parameter_count)
    single = [held, ca.SX.sym("mu"), ca.SX.sym("sigma"), params, ca.SX.sym("x_b")]
    double = [held, ca.SX.sym("mu", 2), ca.SX.sym("contact", 2), ca.SX.sym("stick", 2)]
    double += [ca.SX.sym("sigma", 2), params, ca.SX.sym("x_b", 2)]

    functions: list[ca.Function] = []
    keys: list[tuple[str, str]] = []
    pieces: list[tuple[ca.Function, ca.Function, ca.Function]] = []
    for stance_leg in biped.leg_names:
        labelling = biped.labellings[stance_leg]
        for kind, domain in _KIND_DOMAIN.items():
            inputs, names = (
                (double, DOUBLE_INPUT_NAMES) if kind == "double" else (single, INPUT_NAMES)
            )
            base = f"{biped.mjmodel_name}_{stance_leg}_{kind}"
            rhs, observe = _closed_loop(biped, controller, labelling, domain, x, inputs, base)
            core = _dopri_core(f"{base}_core", rhs, nx, 2 * n, inputs, list(names))
            observation = ca.Function(
                f"{base}_observe", [x, *inputs], list(observe), ["x", *names], OBSERVE_OUTPUTS
            )
            functions += [
                _step(f"{base}_step", core, rhs, nx, inputs, list(names)),
                _integrate(f"{base}_integrate", core, rhs, nx, inputs, substeps, list(names)),
                observation,
            ]
            keys.append((stance_leg, kind))
            pieces.append((rhs, core, observation))
    library = f"{biped.mjmodel_name}_hybrid_{substeps}"
    compiled = CompiledFunction.bundle(functions, library, compile=compile)
    return {
        key: DomainFunctions(
            key[0],
            key[1],
            step=compiled[3 * i],
            integrate=compiled[3 * i + 1],
            observe=compiled[3 * i + 2],
            rhs=pieces[i][0],
            core=pieces[i][1],
            observation=pieces[i][2],
        )
        for i, key in enumerate(keys)
    }


def _guard_vector(kind: str, values: dict[Guard | GuardSlot, ca.SX]) -> ca.SX:
    """The guard expressions of domain ``kind`` (keyed by :class:`Guard` or :class:`GuardSlot`)
    stacked in the order of :data:`.guards.GUARDS`, which every reader of the vector follows."""
    slots = {key if isinstance(key, GuardSlot) else GuardSlot(key): v for key, v in values.items()}
    if set(slots) != set(GUARDS[kind]):
        raise AssertionError(f"the {kind} guards built do not match the guard table")
    return ca.vertcat(*(slots[slot] for slot in GUARDS[kind]))


def _saturate(torque: ca.SX, low: ca.DM, high: ca.DM) -> ca.SX:
    """Clip to [low, high] without hiding a NaN (C's fmin and fmax would return the bound)."""
    return torque - ca.fmax(torque - high, 0) + ca.fmax(low - torque, 0)


def _closed_loop(
    biped: BipedDynamics,
    controller: Controller,
    labelling,
    domain: Domain,
    x: ca.SX,
    inputs: list[ca.SX],
    name: str,
) -> tuple[ca.Function, tuple[ca.SX, ...]]:
    """The closed-loop right-hand side as a Function of (x, inputs), and observations at x."""
    sym = biped.symbolic
    n = biped.n
    q, qd = sym.q, sym.qd
    stance = sym.feet[labelling.stance_leg]
    swing = sym.feet[labelling.swing_leg]
    actuation = ca.DM(sym.B)
    if domain is Domain.DOUBLE:
        held, mu, contact, stick, sigma, params, boundary = inputs
        dynamics = double_support_dynamics(
            sym.D,
            sym.H,
            actuation,
            (stance.jacobian, swing.jacobian),
            (stance.jacobian_dot_qd, swing.jacobian_dot_qd),
            mu,
            stick,
            sigma,
            contact,
        )
        # The controller keeps its single-support law: it sees the stance foot's own dynamics in
        # its current mode (an IO-linearising law cannot invert the double-support dynamics,
        # whose four constraints leave three degrees of freedom for four outputs).
        control = _stance_foot_dynamics(
            sym, actuation, stance, mu[0], contact[0], stick[0], sigma[0]
        )
    else:
        held, mu, sigma, params, boundary = inputs
        dynamics = domain_dynamics(
            sym.D, sym.H, actuation, stance.jacobian, stance.jacobian_dot_qd, domain, mu, sigma
        )
        control = dynamics
    order, act_order = labelling.dof_order, labelling.actuator_order
    context = ControlContext(
        dynamics=sym,
        labelling=labelling,
        domain=domain,
        q_mujoco=q,
        qd_mujoco=qd,
        q=q[order],
        qd=qd[order],
        drift=control.drift[order],
        input_matrix=control.input_matrix[order, act_order],
        mu=mu if domain is not Domain.DOUBLE else mu[0],
        slip_direction=sigma if domain is not Domain.DOUBLE else sigma[0],
    )
    limits = biped.torque_limits[act_order]  # stance order
    low, high = ca.DM(limits[:, 0]), ca.DM(limits[:, 1])
    reference = controller.torque(context, params)
    applied = _saturate(reference + held, low, high)
    applied_mujoco = ca.SX.zeros(applied.shape[0])
    for i, actuator in enumerate(act_order):
        applied_mujoco[int(actuator)] = applied[i]

    qdd = dynamics.acceleration(applied_mujoco)
    force = dynamics.contact_force(applied_mujoco)
    power = (actuation.T @ qd) * applied_mujoco  # per actuator, W
    if domain is Domain.DOUBLE:
        # Per foot: sigma xd_s while slipping (0 while sticking), and its friction power.
        slip_speeds = [
            (1 - stick[i]) * sigma[i] * foot.velocity[0] for i, foot in enumerate((stance, swing))
        ]
        slip_speed = slip_speeds[0] + slip_speeds[1]
        friction_power = mu[0] * force[1] * slip_speeds[0] + mu[1] * force[3] * slip_speeds[1]
    else:
        slip_speed = sigma * stance.velocity[0] if domain.kind == "slip" else ca.SX(0)
        friction_power = mu * force[1] * slip_speed
    accounts = ca.vertcat(
        ca.sum1(power),
        positive_power(applied_mujoco, actuation.T @ qd),
        friction_power,
        slip_speed,
        ca.sumsqr(applied),
    )
    values: dict[Guard | GuardSlot, ca.SX]
    if domain.kind == "stick":
        values = {
            Guard.SLIP_BACKWARD: mu * force[1] - force[0],
            Guard.SLIP_FORWARD: mu * force[1] + force[0],
            Guard.LIFTOFF: force[1],
            Guard.TOUCHDOWN: swing.position[1],
        }
    elif domain.kind == "slip":
        values = {
            Guard.STOP: slip_speed,
            Guard.LIFTOFF: force[1],
            Guard.PAINLEVE: dynamics.painleve,
            Guard.TOUCHDOWN: swing.position[1],
            Guard.PATCH: sigma * (boundary - stance.position[0]),
        }
    elif domain is Domain.DOUBLE:
        values = {GuardSlot(Guard.PAINLEVE): dynamics.painleve}
        for i, foot in enumerate((stance, swing)):
            force_x, force_z, sticking = force[2 * i], force[2 * i + 1], stick[i] > 0.5
            per_foot = {
                Guard.SLIP_BACKWARD: ca.if_else(sticking, mu[i] * force_z - force_x, 1),
                Guard.SLIP_FORWARD: ca.if_else(sticking, mu[i] * force_z + force_x, 1),
                Guard.STOP: ca.if_else(sticking, 1, sigma[i] * foot.velocity[0]),
                Guard.LIFTOFF: force_z,
                Guard.PATCH: ca.if_else(sticking, 1, sigma[i] * (boundary[i] - foot.position[0])),
            }
            values.update({GuardSlot(guard, i): value for guard, value in per_foot.items()})
    else:
        values = {Guard.STANCE_TOUCHDOWN: stance.position[1], Guard.TOUCHDOWN: swing.position[1]}
    guards = _guard_vector(domain.kind, values)
    feet_acceleration = ca.vertcat(
        stance.jacobian @ qdd + stance.jacobian_dot_qd, swing.jacobian @ qdd + swing.jacobian_dot_qd
    )
    forces = force if domain is Domain.DOUBLE else ca.vertcat(force, ca.SX.zeros(2))

    state = ca.vertcat(q, qd, ca.SX.sym("w", x.shape[0] - 2 * n))
    derivative = ca.vertcat(qd, qdd, accounts)
    reference_saturated = _saturate(reference, low, high)
    outputs = (applied, reference_saturated, forces, guards, qdd, feet_acceleration)
    # Common subexpressions merged (a fifth fewer operations): the same operations on the same
    # values, so the same numbers, in the function every Runge-Kutta stage calls.
    rhs = ca.Function(f"{name}_rhs", [state, *inputs], list(ca.cse([derivative, guards])))
    observe_fn = ca.Function("observe", [state, *inputs], list(outputs))
    return rhs, tuple(observe_fn(x, *inputs))


def _stance_foot_dynamics(sym, actuation, stance, mu, contact, stick, sigma):
    """The stance foot's single-support dynamics in its mode (sticking, slipping with sigma, or
    in the air): what the controller sees in the single-support domain of that mode, so that a
    candidate mode solved here agrees with the domain the simulator then integrates."""
    sticking, slipping, flying = (
        domain_dynamics(
            sym.D, sym.H, actuation, stance.jacobian, stance.jacobian_dot_qd, domain, mu, sigma
        )
        for domain in (Domain.STICK, Domain.SLIP_FORWARD, Domain.FLIGHT)
    )

    def select(field: str) -> ca.SX:
        grounded = ca.if_else(stick > 0.5, getattr(sticking, field), getattr(slipping, field))
        return ca.if_else(contact > 0.5, grounded, getattr(flying, field))

    return _Selected(drift=select("drift"), input_matrix=select("input_matrix"))


@dataclass(frozen=True)
class _Selected:
    drift: ca.SX
    input_matrix: ca.SX


# Dormand-Prince 5(4) tableau: nodes, stage coefficients, 5th-order weights (the last stage row)
# and the difference between the 5th- and the embedded 4th-order weights.
_DP_A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_DP_ERROR = (
    71 / 57600,
    0.0,
    -71 / 16695,
    71 / 1920,
    -17253 / 339200,
    22 / 525,
    -1 / 40,
)


def _dopri_core(
    name: str, rhs: ca.Function, nx: int, n_checked: int, inputs: list[ca.SX], names: list[str]
) -> ca.Function:
    """One step from ``z = (x, f(x))`` to ``(x_next, f(x_next))``, guards and error norm.

    The error norm is ``max_i |e_i| / (tol (1 + |x_i|))`` over the first ``n_checked`` entries
    (q and qd; the running integrals are not controlled): below 1, the step meets ``tol``.
    Built as an MX graph that calls ``rhs``, so the generated C holds the dynamics once rather
    than once per stage.
    """
    z = ca.MX.sym("z", 2 * nx)
    args = _mx_like(inputs, names)
    h, tol = ca.MX.sym("h"), ca.MX.sym("tol")
    x = z[:nx]
    stages = [z[nx:]]
    guards = None
    for row in _DP_A[1:]:
        increment = sum((a * k for a, k in zip(row, stages, strict=False) if a != 0.0), ca.MX(0))
        derivative, guards = rhs(x + h * increment, *args)
        stages.append(derivative)
    # The last row of the tableau is the fifth-order solution itself (FSAL): the last stage was
    # evaluated at x_next, so its derivative and guards belong to x_next.
    x_next = x + h * sum(
        (b * k for b, k in zip(_DP_A[-1], stages, strict=False) if b != 0.0), ca.MX(0)
    )
    error = h * sum((e * k for e, k in zip(_DP_ERROR, stages, strict=True) if e != 0.0), ca.MX(0))
    scale = tol * (1 + ca.fabs(x[:n_checked]))
    error_norm = ca.mmax(ca.fabs(error[:n_checked]) / scale)
    return ca.Function(
        name,
        [z, *args, h, tol],  # type: ignore[list-item]
        [ca.vertcat(x_next, stages[-1]), guards, error_norm],  # type: ignore[list-item]
        ["z", *names, "h", "tol"],
        ["z_next", "guards", "error"],
    )


def _mx_like(inputs: list[ca.SX], names: list[str]) -> list[ca.MX]:
    return [ca.MX.sym(label, symbol.shape[0]) for label, symbol in zip(names, inputs, strict=True)]


def _step(
    name: str,
    core: ca.Function,
    rhs: ca.Function,
    nx: int,
    inputs: list[ca.SX],
    names: list[str],
) -> ca.Function:
    """One step from a state alone (the first stage evaluated here)."""
    x = ca.MX.sym("x", nx)
    args = _mx_like(inputs, names)
    h, tol = ca.MX.sym("h"), ca.MX.sym("tol")
    derivative, _ = rhs(x, *args)
    z_next, guards, error = core(ca.vertcat(x, derivative), *args, h, tol)
    return ca.Function(
        name,
        [x, *args, h, tol],
        [z_next[:nx], guards, error],
        ["x", *names, "h", "tol"],
        ["x_next", "guards", "error"],
    )


def _integrate(
    name: str,
    core: ca.Function,
    rhs: ca.Function,
    nx: int,
    inputs: list[ca.SX],
    substeps: int,
    names: list[str],
) -> ca.Function:
    """``substeps`` steps of equal length in one compiled loop."""
    x0 = ca.MX.sym("x", nx)
    args = _mx_like(inputs, names)
    h, tol = ca.MX.sym("h"), ca.MX.sym("tol")
    derivative, _ = rhs(x0, *args)
    chained = core.mapaccum("loop", substeps)
    repeated = [ca.repmat(a, 1, substeps) for a in [*args, h, tol]]
    z, guards, errors = chained(ca.vertcat(x0, derivative), *repeated)
    return ca.Function(
        name,
        [x0, *args, h, tol],
        [z[:nx, :], guards, errors],
        ["x", *names, "h", "tol"],
        ["states", "guards", "errors"],
    )
