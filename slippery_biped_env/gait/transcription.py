"""Hermite-Simpson direct collocation of a :class:`GaitProblem` as a CasADi ``Opti`` program.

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
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from slippery_biped_env.control.virtual_constraints import VirtualConstraints
from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.gait.problem import GaitProblem
from slippery_biped_env.hybrid import Domain, slipping_impact, sticking_impact

__all__ = ["HermiteSimpson", "PhaseVariables"]


@dataclass
class PhaseVariables:
    """Decision variables of one phase: matrices with one column per node."""

    domain: Domain
    duration: ca.MX
    q: ca.MX
    qd: ca.MX
    qdd: ca.MX
    u: ca.MX
    force: ca.MX

    @property
    def nodes(self) -> int:
        return int(self.q.shape[1])


class HermiteSimpson:
    """The collocation NLP of one gait problem; :meth:`solve` runs IPOPT on it."""

    def __init__(self, problem: GaitProblem, biped: BipedDynamics | None = None):
        self.problem = problem
        self.biped = biped if biped is not None else BipedDynamics.from_robot(problem.robot)
        self.stance_leg, self.swing_leg = self.biped.leg_names
        self.labelling = self.biped.labellings[self.stance_leg]
        self._indices()
        self._functions()
        self.opti = ca.Opti()
        self._variables()
        self._constraints()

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
        opti, n = self.opti, self.biped.n
        m = self.biped.symbolic.B.shape[1]
        self.alpha = opti.variable(len(self.actuated_dofs), 5)
        self.p0, self.p1 = opti.variable(), opti.variable()
        self.phases: list[PhaseVariables] = []
        for phase in self.problem.phases:
            nodes = 2 * phase.intervals + 1
            self.phases.append(
                PhaseVariables(
                    domain=phase.domain,
                    duration=opti.variable(),
                    q=opti.variable(n, nodes),
                    qd=opti.variable(n, nodes),
                    qdd=opti.variable(n, nodes),
                    u=opti.variable(m, nodes),
                    force=opti.variable(2, nodes),
                )
            )

    @property
    def step_duration(self) -> ca.MX:
        return sum((p.duration for p in self.phases), ca.MX(0))

    @property
    def first(self) -> PhaseVariables:
        return self.phases[0]

    @property
    def last(self) -> PhaseVariables:
        return self.phases[-1]

    # ----------------------------------------------------------------- constraints

    def _constraints(self) -> None:
        opti, problem = self.opti, self.problem
        mu = problem.design_mu
        cost = ca.MX(0)
        for index, (spec, phase) in enumerate(zip(problem.phases, self.phases, strict=True)):
            opti.subject_to(opti.bounded(spec.min_duration_s, phase.duration, spec.max_duration_s))
            cost += self._collocation(phase, spec.intervals)
            self._node_constraints(phase, mu)
            if index + 1 < len(self.phases):
                following = self.phases[index + 1]
                opti.subject_to(phase.q[:, -1] == following.q[:, 0])
                opti.subject_to(phase.qd[:, -1] == following.qd[:, 0])
            if phase.domain.kind == "slip":
                self._slip_phase_ends(phase)
        self._boundary_constraints(mu)
        opti.minimize(cost)

    def _slip_phase_ends(self, phase: PhaseVariables) -> None:
        """C4 at the slip -> stick switch: zero slip velocity; and the slip distance, if set."""
        ends = [
            self.node_terms(
                phase.q[:, i], phase.qd[:, i], phase.qdd[:, i], phase.u[:, i], phase.force[:, i]
            )
            for i in (0, -1)
        ]
        (_, _, _, start_position, _, _), (_, _, end_velocity, end_position, _, _) = ends
        self.opti.subject_to(end_velocity[0] == 0)
        if self.problem.slip_distance_m is not None:
            sigma = phase.domain.slip_direction
            distance = sigma * (end_position[0] - start_position[0])
            self.opti.subject_to(distance == self.problem.slip_distance_m)

    def _collocation(self, phase: PhaseVariables, intervals: int) -> ca.MX:
        """Hermite-Simpson defects of one phase; returns its integral of u^T u."""
        h = phase.duration / intervals
        k, mid, nxt = slice(0, -2, 2), slice(1, -1, 2), slice(2, None, 2)
        q, qd, qdd = phase.q, phase.qd, phase.qdd
        opti = self.opti
        opti.subject_to(q[:, nxt] - q[:, k] == h / 6 * (qd[:, k] + 4 * qd[:, mid] + qd[:, nxt]))
        opti.subject_to(
            qd[:, nxt] - qd[:, k] == h / 6 * (qdd[:, k] + 4 * qdd[:, mid] + qdd[:, nxt])
        )
        opti.subject_to(q[:, mid] == (q[:, k] + q[:, nxt]) / 2 + h / 8 * (qd[:, k] - qd[:, nxt]))
        opti.subject_to(
            qd[:, mid] == (qd[:, k] + qd[:, nxt]) / 2 + h / 8 * (qdd[:, k] - qdd[:, nxt])
        )
        effort = ca.sum1(phase.u**2)
        return h / 6 * ca.sum2(effort[:, k] + 4 * effort[:, mid] + effort[:, nxt])

    def _node_constraints(self, phase: PhaseVariables, mu: float) -> None:
        opti, problem, nodes = self.opti, self.problem, phase.nodes
        residual, foot_acc, foot_vel, _, swing_pos, _ = self.node_terms.map(nodes)(
            phase.q, phase.qd, phase.qdd, phase.u, phase.force
        )
        y, y_dot, y_ddot, _ = self.output_terms.map(nodes)(
            phase.q, phase.qd, phase.qdd, self.alpha, self.p0, self.p1
        )
        eps = problem.epsilon
        opti.subject_to(ca.vec(residual) == 0)
        opti.subject_to(ca.vec(y_ddot + 2 * eps * y_dot + eps**2 * y) == 0)
        force_x, force_z = phase.force[0, :], phase.force[1, :]
        opti.subject_to(problem.min_normal_force_n <= force_z.T)
        if phase.domain is Domain.STICK:
            opti.subject_to(ca.vec(foot_acc) == 0)
            usable = (1 - problem.stick_cone_margin) * mu
            opti.subject_to(opti.bounded(-usable * force_z.T, force_x.T, usable * force_z.T))
        else:
            sigma = phase.domain.slip_direction
            opti.subject_to(foot_acc[1, :].T == 0)
            opti.subject_to(-sigma * mu * force_z.T == force_x.T)
            # sliding the planned way; the last node is the switch to stick (zero slip velocity)
            opti.subject_to(sigma * foot_vel[0, :-1].T >= problem.min_slip_speed_mps)
        limit = self.biped.torque_limits
        low, high = ca.repmat(limit[:, 0], 1, nodes), ca.repmat(limit[:, 1], 1, nodes)
        opti.subject_to(opti.bounded(ca.vec(low), ca.vec(phase.u), ca.vec(high)))
        speed = problem.joint_speed_limit_rps
        opti.subject_to(opti.bounded(-speed, ca.vec(phase.qd[list(self.actuated_dofs), :]), speed))
        opti.subject_to(ca.vec(phase.q[self.knee_dofs, :]) >= problem.min_knee_rad)
        pitch = problem.max_pitch_rad
        opti.subject_to(opti.bounded(-pitch, phase.q[self.pitch_dof, :].T, pitch))
        for dof, (lowest, highest) in self.joint_ranges:
            opti.subject_to(opti.bounded(lowest, phase.q[dof, :].T, highest))
        # The swing foot stays above the ground between lift-off (the step's first node) and
        # touchdown (its last); a junction between phases is the last node of the earlier one.
        last = phase is self.phases[-1]
        first = phase is self.phases[0]
        opti.subject_to(swing_pos[1, (1 if first else 0) : (-1 if last else None)].T >= 0)

    def _boundary_constraints(self, mu: float) -> None:
        opti, problem = self.opti, self.problem
        first, last = self.first, self.last
        q_end, qd_end = last.q[:, -1], last.qd[:, -1]
        # Virtual constraints hold exactly at the start of the step (impact invariance).
        y, y_dot, _, _ = self.output_terms(
            first.q[:, 0], first.qd[:, 0], first.qdd[:, 0], self.alpha, self.p0, self.p1
        )
        opti.subject_to(y == 0)
        opti.subject_to(y_dot == 0)
        opti.subject_to(self.p0 == self.phase_position(first.q[:, 0]))
        opti.subject_to(self.p1 == self.phase_position(q_end))
        # Touchdown: the swing foot reaches the ground, moving down, one step ahead.
        _, _, _, _, swing_end, swing_vel_end = self.node_terms(
            q_end, qd_end, last.qdd[:, -1], last.u[:, -1], last.force[:, -1]
        )
        step_length = swing_end[0]
        opti.subject_to(swing_end[1] == 0)
        opti.subject_to(swing_vel_end[1] <= -problem.min_touchdown_speed_mps)
        opti.subject_to(step_length == problem.speed_mps * self.step_duration)
        # Swing clearance, at least, at the middle node of the longest phase (mid-step for the
        # sticky gait, about 60 % into the step for the slippery one).
        longest = max(self.phases, key=lambda p: p.nodes)
        _, _, _, _, swing_mid, _ = self.node_terms(
            longest.q[:, longest.nodes // 2],
            longest.qd[:, longest.nodes // 2],
            longest.qdd[:, longest.nodes // 2],
            longest.u[:, longest.nodes // 2],
            longest.force[:, longest.nodes // 2],
        )
        opti.subject_to(swing_mid[1] >= problem.clearance_m)
        # The impact law, then relabelling and the shift back by one step length.
        self.impulse, self.qd_plus, swing_vel_plus, stance_vel_plus, would_stick = (
            self.impact_terms(q_end, qd_end)
        )
        opti.subject_to(stance_vel_plus[1] >= problem.min_liftoff_speed_mps)
        impulse_x, impulse_z = self.impulse[0], self.impulse[1]
        opti.subject_to(impulse_z >= 0)
        if problem.impact == "stick":
            opti.subject_to(opti.bounded(-mu * impulse_z, impulse_x, mu * impulse_z))
        else:
            sigma = problem.impact_slip_direction
            opti.subject_to(sigma * swing_vel_plus[0] >= problem.min_slip_speed_mps)
            opti.subject_to(-sigma * would_stick[0] >= mu * would_stick[1])
        shift = np.zeros(self.biped.n)
        shift[self.x_dof] = 1.0
        opti.subject_to(first.q[:, 0] == q_end[list(self.relabel)] - step_length * shift)
        opti.subject_to(first.qd[:, 0] == self.qd_plus[list(self.relabel)])
        self.step_length = step_length

    # ----------------------------------------------------------------- solving

    def set_initial(self, guess: dict[str, object]) -> None:
        """Initial values: ``alpha``, ``p0``, ``p1`` and per phase
        ``durations`` plus node arrays ``q``, ``qd``, ``qdd``, ``u``, ``force`` (lists)."""
        opti = self.opti
        for name in ("alpha", "p0", "p1"):
            opti.set_initial(getattr(self, name), guess[name])  # type: ignore[call-overload]
        for i, phase in enumerate(self.phases):
            opti.set_initial(phase.duration, guess["durations"][i])  # type: ignore[index]
            for name in ("q", "qd", "qdd", "u", "force"):
                opti.set_initial(getattr(phase, name), guess[name][i])  # type: ignore[index]

    def solve(self, *, verbose: bool = True, max_iterations: int = 1000) -> ca.OptiSol:
        """Run IPOPT (MUMPS); IPOPT prints its iterations when ``verbose``."""
        self.opti.solver(
            "ipopt",
            {"print_time": False, "record_time": True, "expand": True},
            {
                "max_iter": max_iterations,
                "print_level": 5 if verbose else 0,
                "tol": 1e-8,
                "linear_solver": "mumps",
                "mu_strategy": "adaptive",
                "sb": "yes",  # no banner
                "hessian_approximation": "limited-memory",
            },
        )
        return self.opti.solve()
