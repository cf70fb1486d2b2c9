"""Hermite-Simpson direct collocation of a :class:`GaitProblem`, as a :class:`.SeparableNLP`.

Each phase (contact domain) of the step has ``2N + 1`` nodes on ``N`` intervals of equal length
``T_phase / N``: the knots and the interval midpoints. Every node carries ``q, qd, qdd`` (MuJoCo dof
order, left leg in stance), torques ``u`` and the stance-foot force ``lambda``; per interval the
Hermite-Simpson conditions tie them together (separated form):

    q_{k+2} - q_k = h/6 (qd_k + 4 qd_{k+1} + qd_{k+2})
    q_{k+1} = (q_k + q_{k+2})/2 + h/8 (qd_k - qd_{k+2})

and likewise for ``qd`` with ``qdd``. Constraint placement follows FROST, which keeps the NLP
square where it must be (imposing everything everywhere over-determines it):

* C1 at every node: the equation of motion, the contact constraint at acceleration level, and the
  closed-loop virtual constraints ``y_ddot + 2 eps y_dot + eps^2 y = 0``; ``y = y_dot = 0`` at the
  first node only. One ``alpha, p0, p1`` for the whole step.
* C2: continuity between phases; the impact law at the end, the legs relabelled and the robot
  shifted by one step length back to the first node. The stance foot's position and velocity at
  the first node follow from periodicity and are not imposed again.
* C3: torque, joint-speed, knee, pitch and joint-range limits, swing-foot clearance, positive
  normal force, the swing foot descending at touchdown and the old stance foot lifting off after
  it, and the target average speed.
* C4: the friction cone in stick; ``lambda_x = -sigma mu lambda_z`` with a fixed slip direction in
  slip, zero slip velocity at the slip -> stick switch, and for a slipping impact an impulse on the
  cone whose sticking counterpart lies outside it.

Cost: ``int u^T u dt`` by Simpson's rule.

Every constraint is one of a few blocks, each an SX function of one node's, one interval's or the
step's boundary variables, so that IPOPT gets the exact Hessian of the Lagrangian at the cost of
one node's Hessian mapped over the mesh (:mod:`.separable`). The limits that bound a single
variable (torques, joint speeds and ranges, knees, pitch, normal force, phase durations) are the
variables' own bounds.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from slippery_biped_env.control.virtual_constraints import VirtualConstraints
from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.gait.problem import GaitProblem
from slippery_biped_env.gait.separable import SeparableNLP
from slippery_biped_env.hybrid import Domain, slipping_impact, sticking_impact

__all__ = ["MUMPS_OPTIONS", "WARM_START_OPTIONS", "HermiteSimpson", "PhaseVariables", "Solution"]

#: MUMPS's settings for the collocation KKT systems: METIS's nested-dissection ordering (less
#: fill-in around the columns that every node shares: ``alpha``, ``p0``, ``p1``, the durations)
#: and no row and column scaling (the automatic choice costs a third of each factorisation and,
#: on these systems, extra iterations). Cold solves of the 15 shipped gaits take 0.6-2.6 s with
#: them and 1.1-7 s without them (one, 144 s), to the same costs.
MUMPS_OPTIONS = {"mumps_pivot_order": 5, "mumps_scaling": 0}

#: IPOPT's settings for a start from a solved orbit. By default IPOPT pushes the start 1 % into
#: the bounds' interior and opens with a barrier parameter of 0.1, which undoes most of a good
#: guess; a small, monotonically decreasing barrier that starts near the end of the central path
#: keeps it, and halves the iterations of a solve from a neighbouring library gait (12-16 instead
#: of 20-28 for the shipped sticky and slippery gaits).
WARM_START_OPTIONS = {
    "mu_strategy": "monotone",
    "mu_init": 1e-4,
    "bound_push": 1e-6,
    "bound_frac": 1e-6,
}


@dataclass
class PhaseVariables:
    """Decision variables of one phase, as indices into the program's variable vector: matrices
    with one column per node (``duration`` a single index)."""

    domain: Domain
    intervals: int
    duration: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    u: np.ndarray
    force: np.ndarray

    @property
    def nodes(self) -> int:
        return int(self.q.shape[1])

    def node(self, i: int) -> list[np.ndarray]:
        """The node's (q, qd, qdd, u, force) indices, in ``node_terms``' argument order."""
        return [self.q[:, i], self.qd[:, i], self.qdd[:, i], self.u[:, i], self.force[:, i]]


@dataclass(frozen=True)
class Solution:
    """IPOPT's answer: the variable vector, the cost and the solver's statistics."""

    x: np.ndarray
    cost: float
    stats: dict

    def value(self, indices: np.ndarray) -> np.ndarray:
        """The solved values of the variables ``indices`` names, in its shape."""
        return self.x[np.asarray(indices)]


class HermiteSimpson:
    """The collocation NLP of one gait problem; :meth:`solve` runs IPOPT on it."""

    def __init__(self, problem: GaitProblem, biped: BipedDynamics | None = None):
        self.problem = problem
        self.biped = biped if biped is not None else BipedDynamics.from_robot(problem.robot)
        self.stance_leg, self.swing_leg = self.biped.leg_names
        self.labelling = self.biped.labellings[self.stance_leg]
        self._indices()
        self._functions()
        self.nlp = SeparableNLP()
        self._variables()
        self._constraints()
        self._initial = np.zeros(self.nlp.size)

    # ----------------------------------------------------------------- model pieces

    def _indices(self) -> None:
        tree = self.biped.tree
        joints = {j.dof: j for body in tree.bodies for j in body.joints}
        base = tree.base_dofs
        slides_x = [
            d for d in base if joints[d].kind == "slide" and joints[d].direction == (1.0, 0.0)
        ]
        hinges = [d for d in base if joints[d].kind == "hinge"]
        if len(slides_x) != 1 or len(hinges) != 1:
            raise ValueError("the gait optimiser needs a base with one x slide and one pitch hinge")
        self.x_dof, self.pitch_dof = slides_x[0], hinges[0]
        self.actuated_dofs = self.labelling.actuated_dofs
        self.knee_dofs = [leg.dofs[-1] for leg in tree.legs]
        self.joint_ranges = [(d, joints[d].range) for d in self.actuated_dofs if joints[d].limited]
        right = self.biped.labellings[self.swing_leg]
        # Relabelling after the impact: q_next = q_end[relabel] (then shifted back by a step).
        self.relabel = np.empty(self.biped.n, dtype=int)
        self.relabel[self.labelling.dof_order] = right.dof_order

    def _functions(self) -> None:
        s = self.biped.symbolic
        q, qd = s.q, s.qd
        n, m = self.biped.n, s.B.shape[1]
        qdd, u, force = ca.SX.sym("qdd", n), ca.SX.sym("u", m), ca.SX.sym("f", 2)
        stance, swing = s.feet[self.stance_leg], s.feet[self.swing_leg]
        residual = s.D @ qdd + s.H - ca.DM(s.B) @ u - stance.jacobian.T @ force
        self.node_terms = ca.Function(
            "node_terms",
            [q, qd, qdd, u, force],
            [
                residual,
                stance.jacobian @ qdd + stance.jacobian_dot_qd,
                stance.velocity,
                stance.position,
                swing.position,
                swing.velocity,
            ],
        )
        constraints = VirtualConstraints(s, self.labelling, self.problem.phase_variable)
        alpha = ca.SX.sym("alpha", constraints.n_outputs, 5)
        p0, p1 = ca.SX.sym("p0"), ca.SX.sym("p1")
        terms = constraints.outputs(alpha, p0, p1)
        self.output_terms = ca.Function(
            "outputs",
            [q, qd, qdd, alpha, p0, p1],
            [
                terms.y,
                terms.jacobian @ qd,
                terms.jacobian @ qdd + terms.jacobian_dot_qd,
                terms.tau,
            ],
        )
        self.phase_position = ca.Function("phase_position", [q], [constraints.position])
        # The closing impact, by the impact laws of hybrid.contact (the simulator's own): the
        # impulse and post-impact velocity, the landing and trailing feet's velocities after it,
        # and the impulse a sticking impact would need (C4 asks a slipping one to exceed it).
        sticking = sticking_impact(s.D, swing.jacobian, qd)
        if self.problem.impact == "stick":
            impact = sticking
        else:
            sigma = self.problem.impact_slip_direction
            impact = slipping_impact(s.D, swing.jacobian, qd, self.problem.design_mu, sigma)
        self.impact_terms = ca.Function(
            "impact_terms",
            [q, qd],
            [
                impact.impulse,
                impact.qd_plus,
                swing.jacobian @ impact.qd_plus,
                stance.jacobian @ impact.qd_plus,
                sticking.impulse,
            ],
        )

    # ----------------------------------------------------------------- variables

    def _variables(self) -> None:
        """Every phase's nodes and duration, and the step's ``alpha``, ``p0``, ``p1``; the limits
        on single variables are their bounds (C3)."""
        nlp, problem, n = self.nlp, self.problem, self.biped.n
        limits = self.biped.torque_limits
        m = limits.shape[0]
        self.alpha = nlp.variable(len(self.actuated_dofs), 5)
        self.p0, self.p1 = nlp.variable(), nlp.variable()
        self.phases: list[PhaseVariables] = []
        for spec in problem.phases:
            nodes = 2 * spec.intervals + 1
            phase = PhaseVariables(
                domain=spec.domain,
                intervals=spec.intervals,
                duration=nlp.variable(lower=spec.min_duration_s, upper=spec.max_duration_s),
                q=nlp.variable(n, nodes),
                qd=nlp.variable(n, nodes),
                qdd=nlp.variable(n, nodes),
                u=nlp.variable(m, nodes, lower=limits[:, :1], upper=limits[:, 1:]),
                force=nlp.variable(2, nodes),
            )
            speed = problem.joint_speed_limit_rps
            nlp.bound(phase.qd[list(self.actuated_dofs)], -speed, speed)
            nlp.bound(phase.q[self.knee_dofs], lower=problem.min_knee_rad)
            nlp.bound(phase.q[self.pitch_dof], -problem.max_pitch_rad, problem.max_pitch_rad)
            for dof, (lowest, highest) in self.joint_ranges:
                nlp.bound(phase.q[dof], lowest, highest)
            nlp.bound(phase.force[1], lower=problem.min_normal_force_n)
            self.phases.append(phase)

    @property
    def first(self) -> PhaseVariables:
        return self.phases[0]

    @property
    def last(self) -> PhaseVariables:
        return self.phases[-1]

    # ----------------------------------------------------------------- constraints

    def _constraints(self) -> None:
        for index, phase in enumerate(self.phases):
            self._collocation(phase)
            self._node_constraints(phase)
            if index + 1 < len(self.phases):
                following = self.phases[index + 1]
                for name in ("q", "qd"):
                    end, start = getattr(phase, name)[:, -1], getattr(following, name)[:, 0]
                    self.nlp.subject_to(_continuity(end.size), [end, start])
            if phase.domain.kind == "slip":
                self._slip_phase_ends(phase)
        self._boundary_constraints()

    def _slip_phase_ends(self, phase: PhaseVariables) -> None:
        """C4 at the slip -> stick switch: zero slip velocity; and the slip distance, if set."""
        q0, qd0, q1, qd1 = (ca.SX.sym(name, self.biped.n) for name in ("q0", "qd0", "q1", "qd1"))
        zeros = self._unused_node_inputs()
        start_position = self.node_terms(q0, qd0, *zeros)[3]
        _, _, end_velocity, end_position, _, _ = self.node_terms(q1, qd1, *zeros)
        outputs = [end_velocity[0]]
        if self.problem.slip_distance_m is not None:
            sigma = phase.domain.slip_direction
            outputs.append(sigma * (end_position[0] - start_position[0]))
        ends = ca.Function("slip_ends", [q0, qd0, q1, qd1], [ca.vertcat(*outputs)])
        targets = np.array([0.0, self.problem.slip_distance_m or 0.0])[: len(outputs), None]
        self.nlp.subject_to(
            ends, [phase.q[:, 0], phase.qd[:, 0], phase.q[:, -1], phase.qd[:, -1]], targets, targets
        )

    def _unused_node_inputs(self) -> list[ca.SX]:
        """qdd, u and force for a ``node_terms`` call whose outputs do not depend on them."""
        m = self.biped.symbolic.B.shape[1]
        return [ca.SX.zeros(self.biped.n), ca.SX.zeros(m), ca.SX.zeros(2)]

    def _collocation(self, phase: PhaseVariables) -> None:
        """Hermite-Simpson defects of every interval of one phase, and its integral of u^T u."""
        n, m = self.biped.n, self.biped.symbolic.B.shape[1]
        # (knot, midpoint, next knot) of every interval, one column per interval
        k, mid, nxt = slice(0, -2, 2), slice(1, -1, 2), slice(2, None, 2)
        q, qd, qdd = (ca.SX.sym(name, n, 3) for name in ("q", "qd", "qdd"))
        duration = ca.SX.sym("duration")
        h = duration / phase.intervals
        defects = ca.vertcat(
            q[:, 2] - q[:, 0] - h / 6 * (qd[:, 0] + 4 * qd[:, 1] + qd[:, 2]),
            qd[:, 2] - qd[:, 0] - h / 6 * (qdd[:, 0] + 4 * qdd[:, 1] + qdd[:, 2]),
            q[:, 1] - (q[:, 0] + q[:, 2]) / 2 - h / 8 * (qd[:, 0] - qd[:, 2]),
            qd[:, 1] - (qd[:, 0] + qd[:, 2]) / 2 - h / 8 * (qdd[:, 0] - qdd[:, 2]),
        )
        interval = ca.Function("hermite_simpson", [q, qd, qdd, duration], [defects])

        def per_interval(values: np.ndarray) -> np.ndarray:
            """(rows, nodes) indices -> (3 rows, intervals): the three nodes, column-major."""
            return np.concatenate([values[:, k], values[:, mid], values[:, nxt]], axis=0)

        durations = np.repeat(phase.duration.reshape(1, 1), phase.intervals, axis=1)
        self.nlp.subject_to(
            interval,
            [per_interval(phase.q), per_interval(phase.qd), per_interval(phase.qdd), durations],
        )
        u = ca.SX.sym("u", m, 3)
        effort = ca.sum1(u**2)
        simpson = ca.Function(
            "effort", [u, duration], [h / 6 * (effort[0] + 4 * effort[1] + effort[2])]
        )
        self.nlp.minimize(simpson, [per_interval(phase.u), durations])

    def _node_constraints(self, phase: PhaseVariables) -> None:
        """C1 at every node (equation of motion, contact, closed-loop virtual constraints), the
        friction law of the phase's domain (C4) and the swing foot above the ground (C3)."""
        problem, nodes, n = self.problem, phase.nodes, self.biped.n
        m = self.biped.symbolic.B.shape[1]
        q, qd, qdd = (ca.SX.sym(name, n) for name in ("q", "qd", "qdd"))
        u, force = ca.SX.sym("u", m), ca.SX.sym("force", 2)
        alpha = ca.SX.sym("alpha", *self.alpha.shape)
        p0, p1 = ca.SX.sym("p0"), ca.SX.sym("p1")
        residual, foot_acc, foot_vel, _, swing_pos, _ = self.node_terms(q, qd, qdd, u, force)
        y, y_dot, y_ddot, _ = self.output_terms(q, qd, qdd, alpha, p0, p1)
        eps, mu = problem.epsilon, problem.design_mu
        force_x, force_z = force[0], force[1]
        outputs = [residual, y_ddot + 2 * eps * y_dot + eps**2 * y]
        lower = [np.zeros(n + y.shape[0])]
        upper = [np.zeros(n + y.shape[0])]
        if phase.domain is Domain.STICK:
            usable = (1 - problem.stick_cone_margin) * mu
            outputs += [foot_acc, usable * force_z - force_x, usable * force_z + force_x]
            lower += [np.zeros(4)]
            upper += [np.array([0.0, 0.0, np.inf, np.inf])]
        else:
            sigma = phase.domain.slip_direction
            outputs += [foot_acc[1], force_x + sigma * mu * force_z, sigma * foot_vel[0]]
            lower += [np.array([0.0, 0.0, problem.min_slip_speed_mps])]
            upper += [np.array([0.0, 0.0, np.inf])]
        outputs.append(swing_pos[1])
        lower.append(np.zeros(1))
        upper.append(np.full(1, np.inf))
        node = ca.Function(
            f"{phase.domain.value}_node",
            [q, qd, qdd, u, force, alpha, p0, p1],
            [ca.vertcat(*outputs)],
        )
        low = np.repeat(np.concatenate(lower)[:, None], nodes, axis=1)
        high = np.repeat(np.concatenate(upper)[:, None], nodes, axis=1)
        if phase.domain.kind == "slip":
            low[-2, -1] = -np.inf  # the last node is the switch to stick (zero slip velocity)
        # The swing foot stays above the ground between lift-off (the step's first node) and
        # touchdown (its last); a junction between phases is the last node of the earlier one.
        if phase is self.first:
            low[-1, 0] = -np.inf
        if phase is self.last:
            low[-1, -1] = -np.inf
        self.nlp.subject_to(
            node,
            [
                *(phase.q, phase.qd, phase.qdd, phase.u, phase.force),
                *(self.alpha.ravel(order="F"), self.p0.reshape(1), self.p1.reshape(1)),
            ],
            low,
            high,
        )

    def _boundary_constraints(self) -> None:
        """Impact invariance, touchdown, clearance, speed, the impact law (C2, C4) and periodicity
        after relabelling the legs and shifting back one step: one function of the step's ends."""
        problem, n, mu = self.problem, self.biped.n, self.problem.design_mu
        q0, qd0, qdd0 = (ca.SX.sym(name, n) for name in ("q0", "qd0", "qdd0"))
        q1, qd1, q_mid = (ca.SX.sym(name, n) for name in ("q1", "qd1", "q_mid"))
        durations = ca.SX.sym("durations", len(self.phases))
        alpha = ca.SX.sym("alpha", *self.alpha.shape)
        p0, p1 = ca.SX.sym("p0"), ca.SX.sym("p1")
        zeros = self._unused_node_inputs()
        rows: list[tuple[ca.SX, float, float]] = []

        def add(expression: ca.SX, lower: float = 0.0, upper: float = 0.0) -> None:
            for i in range(expression.numel()):
                rows.append((expression[i], lower, upper))

        # Virtual constraints hold exactly at the start of the step (impact invariance).
        y, y_dot, _, _ = self.output_terms(q0, qd0, qdd0, alpha, p0, p1)
        add(y)
        add(y_dot)
        add(p0 - self.phase_position(q0))
        add(p1 - self.phase_position(q1))
        # Touchdown: the swing foot reaches the ground, moving down, one step ahead.
        _, _, _, _, swing_end, swing_vel_end = self.node_terms(q1, qd1, *zeros)
        step_length = swing_end[0]
        add(swing_end[1])
        add(swing_vel_end[1], -np.inf, -problem.min_touchdown_speed_mps)
        add(step_length - problem.speed_mps * ca.sum1(durations))
        # Swing clearance, at least, at the middle node of the longest phase (mid-step for the
        # sticky gait, about 60 % into the step for the slippery one).
        swing_mid = self.node_terms(q_mid, ca.SX.zeros(n), *zeros)[4]
        add(swing_mid[1], problem.clearance_m, np.inf)
        # The impact law, then relabelling and the shift back by one step length.
        impulse, qd_plus, swing_vel_plus, stance_vel_plus, would_stick = self.impact_terms(q1, qd1)
        add(stance_vel_plus[1], problem.min_liftoff_speed_mps, np.inf)
        add(impulse[1], 0.0, np.inf)
        if problem.impact == "stick":
            add(mu * impulse[1] - impulse[0], 0.0, np.inf)
            add(mu * impulse[1] + impulse[0], 0.0, np.inf)
        else:
            sigma = problem.impact_slip_direction
            add(sigma * swing_vel_plus[0], problem.min_slip_speed_mps, np.inf)
            add(-sigma * would_stick[0] - mu * would_stick[1], 0.0, np.inf)
        shift = np.zeros(n)
        shift[self.x_dof] = 1.0
        relabel = list(self.relabel)
        add(q0 - (q1[relabel] - step_length * shift))
        add(qd0 - qd_plus[relabel])
        expressions, lower, upper = zip(*rows, strict=True)
        boundary = ca.Function(
            "boundary",
            [q0, qd0, qdd0, q1, qd1, q_mid, durations, alpha, p0, p1],
            [ca.vertcat(*expressions)],
        )
        first, last = self.first, self.last
        longest = max(self.phases, key=lambda p: p.nodes)
        self.nlp.subject_to(
            boundary,
            [
                first.q[:, 0],
                first.qd[:, 0],
                first.qdd[:, 0],
                last.q[:, -1],
                last.qd[:, -1],
                longest.q[:, longest.nodes // 2],
                np.concatenate([p.duration.reshape(1) for p in self.phases]),
                self.alpha.ravel(order="F"),
                self.p0.reshape(1),
                self.p1.reshape(1),
            ],
            np.array(lower)[:, None],
            np.array(upper)[:, None],
        )

    # ----------------------------------------------------------------- solving

    def set_initial(self, guess: dict[str, object]) -> None:
        """Initial values: ``alpha``, ``p0``, ``p1`` and per phase
        ``durations`` plus node arrays ``q``, ``qd``, ``qdd``, ``u``, ``force`` (lists)."""
        x = self._initial
        for name in ("alpha", "p0", "p1"):
            indices = getattr(self, name)
            x[indices] = np.reshape(np.asarray(guess[name], dtype=float), indices.shape)
        for i, phase in enumerate(self.phases):
            x[phase.duration] = guess["durations"][i]  # type: ignore[index]
            for name in ("q", "qd", "qdd", "u", "force"):
                x[getattr(phase, name)] = guess[name][i]  # type: ignore[index]

    def solve(
        self,
        *,
        verbose: bool = True,
        max_iterations: int = 1000,
        hessian: str = "exact",
        warm: bool = False,
    ) -> Solution:
        """Run IPOPT (MUMPS) from the initial values; IPOPT prints its iterations when
        ``verbose``. ``hessian`` is ``"exact"`` (the blocks' own) or ``"limited-memory"``
        (IPOPT's L-BFGS). ``warm`` says that the initial values are a solved orbit
        (:data:`WARM_START_OPTIONS`). The solution is returned whether or not IPOPT succeeded:
        its ``stats["success"]`` and ``stats["return_status"]`` say."""
        if hessian not in ("exact", "limited-memory"):
            raise ValueError(f"hessian must be 'exact' or 'limited-memory', not {hessian!r}")
        solver = self.nlp.solver(
            "gait",
            {
                "print_time": False,
                "record_time": True,
                "ipopt": {
                    "max_iter": max_iterations,
                    "print_level": 5 if verbose else 0,
                    "tol": 1e-8,
                    "linear_solver": "mumps",
                    **MUMPS_OPTIONS,
                    "mu_strategy": "adaptive",
                    "sb": "yes",  # no banner
                    "hessian_approximation": hessian,
                    **(WARM_START_OPTIONS if warm else {}),
                },
            },
        )
        result = solver(x0=self._initial, **self.nlp.bounds())
        return Solution(
            x=np.asarray(result["x"]).ravel(), cost=float(result["f"]), stats=solver.stats()
        )

    def step_ends(self, solution: Solution) -> tuple[float, np.ndarray]:
        """The solved step length (the swing foot's x at touchdown) and the closing impulse."""
        q_end, qd_end = solution.value(self.last.q[:, -1]), solution.value(self.last.qd[:, -1])
        zeros = [np.zeros(z.shape[0]) for z in self._unused_node_inputs()]
        swing_end = self.node_terms(q_end, qd_end, *zeros)[4]
        impulse = self.impact_terms(q_end, qd_end)[0]
        return float(swing_end[0]), np.asarray(impulse).ravel()


@functools.cache
def _continuity(size: int) -> ca.Function:
    """``a - b`` for vectors of ``size`` (the state's continuity between phases)."""
    a, b = ca.SX.sym("a", size), ca.SX.sym("b", size)
    return ca.Function("continuity", [a, b], [a - b])
