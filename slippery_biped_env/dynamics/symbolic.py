"""Planar rigid-body dynamics as CasADi expressions, built from a :class:`PlanarTree`.

The equation of motion of the unconstrained (floating-base) biped is

    D(q) qdd + H(q, qd) = B u + J_x^T lambda_x + J_z^T lambda_z,

with D the mass matrix including the rotors' reflected inertia (MuJoCo ``armature``), H the
Coriolis, centrifugal and gravity terms, and J the Jacobians of the foot contact points. This module
is the one place where D, H, the foot kinematics and the energies are written down. They come out as
CasADi ``SX`` expressions in the robot's generalised coordinates (MuJoCo dof order), so the gait
optimiser can differentiate them and the simulator can fuse them into compiled integrators.

H follows from Lagrange's equations without any hand-derived Christoffel symbols. With
``D = sum_i m_i J_i^T J_i + I_i J_ti^T J_ti + diag(armature)`` over the bodies (``J_i`` the Jacobian
of body i's centre of mass, ``J_ti`` of its pitch angle), the Lagrange form
``H = (d(D qd)/dq) qd - dT/dq + dV/dq`` (``T = qd^T D qd / 2``, ``V`` the potential energy) equals

    H = sum_i m_i J_i^T (Jdot_i qd - g) + I_i J_ti^T (Jdot_ti qd),

the generalised force of each body's velocity-product acceleration and of gravity (the armature is
constant and adds none). That form is built here: its expression is a quarter the size of the
Lagrange form's, and H is most of the right-hand side that the simulator evaluates at every stage
of every step. A test checks the two against each other, and H against MuJoCo's ``qfrc_bias``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from slippery_biped_env.dynamics.planar_tree import PlanarTree

__all__ = ["FootKinematics", "SymbolicDynamics", "planar_rotation"]


def planar_rotation(angle: ca.SX) -> ca.SX:
    """Rotation by ``angle`` about +y, acting on (x, z) vectors (MuJoCo's sense of rotation)."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, s), ca.horzcat(-s, c))


@dataclass(frozen=True)
class FootKinematics:
    """Kinematics of one point foot; rows are (x, z), all in the world frame."""

    position: ca.SX  # 2x1, m
    velocity: ca.SX  # 2x1, m/s
    jacobian: ca.SX  # 2 x n: rows J_x, J_z
    jacobian_dot_qd: ca.SX  # 2x1: Jdot qd, m/s^2
    hip_position: ca.SX  # 2x1: anchor of the leg's first joint, m


@dataclass(frozen=True)
class _Frames:
    origins: list[ca.SX]  # body origins after the body's joints
    angles: list[ca.SX]
    leg_roots: dict[int, ca.SX]  # world anchor of each dof's joint


class SymbolicDynamics:
    """D, H, B, foot kinematics, centre of mass and energies of one planar tree.

    Attributes are CasADi ``SX`` expressions of the symbols ``q`` and ``qd`` (both n x 1, MuJoCo
    dof order); ``B`` is a constant numpy array. ``feet`` maps each leg's name to its
    :class:`FootKinematics`.
    """

    def __init__(self, tree: PlanarTree):
        self.tree = tree
        n = tree.nv
        self.n = n
        self.q = ca.SX.sym("q", n)
        self.qd = ca.SX.sym("qd", n)
        frames = self._forward_kinematics()

        gravity = ca.DM(tree.gravity)
        mass_matrix = ca.SX.zeros(n, n)
        bias = ca.SX.zeros(n)
        potential = ca.SX(0)
        com_sum = ca.SX.zeros(2)
        for body, origin, angle in zip(tree.bodies, frames.origins, frames.angles, strict=True):
            com = origin + planar_rotation(angle) @ ca.DM(body.com)
            jac_linear = ca.jacobian(com, self.q)
            jac_angular = ca.jacobian(angle, self.q)
            mass_matrix += body.mass * (jac_linear.T @ jac_linear)
            mass_matrix += body.inertia_yy * (jac_angular.T @ jac_angular)
            # Jdot qd of the centre of mass and of the angle: d(J qd)/dq qd.
            com_bias = ca.jacobian(jac_linear @ self.qd, self.q) @ self.qd
            angle_bias = ca.jacobian(jac_angular @ self.qd, self.q) @ self.qd
            bias += body.mass * (jac_linear.T @ (com_bias - gravity))
            bias += body.inertia_yy * (jac_angular.T @ angle_bias)
            potential -= body.mass * ca.dot(gravity, com)
            com_sum += body.mass * com
        armature = np.zeros(n)
        for body in tree.bodies:
            for joint in body.joints:
                armature[joint.dof] = joint.armature
        mass_matrix += ca.diag(ca.DM(armature))

        self.D: ca.SX = mass_matrix
        self.kinetic_energy: ca.SX = 0.5 * ca.dot(self.qd, mass_matrix @ self.qd)
        self.potential_energy: ca.SX = potential
        self.H: ca.SX = bias  # (the Lagrange form, in the module docstring)
        self.B: np.ndarray = np.array(tree.actuation)
        self.total_mass: float = tree.total_mass
        self.com: ca.SX = com_sum / self.total_mass
        #: World position (x, z) of each body's frame origin and its pitch angle, by body name.
        self.body_positions: dict[str, ca.SX] = {
            body.name: origin for body, origin in zip(tree.bodies, frames.origins, strict=True)
        }
        self.body_angles: dict[str, ca.SX] = {
            body.name: angle for body, angle in zip(tree.bodies, frames.angles, strict=True)
        }
        self.feet: dict[str, FootKinematics] = {
            leg.name: self._foot(
                frames, leg.body, leg.foot_offset, leg.dofs[0] if leg.dofs else None
            )
            for leg in tree.legs
        }

    def point(self, body: str, offset: tuple[float, float]) -> ca.SX:
        """World (x, z) of a point fixed in ``body`` at ``offset`` (body frame, m)."""
        return self.body_positions[body] + planar_rotation(self.body_angles[body]) @ ca.DM(offset)

    @property
    def energy(self) -> ca.SX:
        """Total mechanical energy T + V, J."""
        return self.kinetic_energy + self.potential_energy

    def _forward_kinematics(self) -> _Frames:
        """World pose of every body, applying each body's joints in MuJoCo's order."""
        origins: list[ca.SX] = []
        angles: list[ca.SX] = []
        anchors: dict[int, ca.SX] = {}
        for body in self.tree.bodies:
            if body.parent < 0:
                parent_origin, parent_angle = ca.SX.zeros(2), ca.SX(0)
            else:
                parent_origin, parent_angle = origins[body.parent], angles[body.parent]
            origin = parent_origin + planar_rotation(parent_angle) @ ca.DM(body.offset)
            angle = parent_angle + body.angle
            for joint in body.joints:
                displacement = self.q[joint.dof] - joint.reference
                if joint.kind == "slide":
                    origin = origin + planar_rotation(angle) @ ca.DM(joint.direction) * displacement
                    anchors[joint.dof] = origin
                else:
                    anchor = origin + planar_rotation(angle) @ ca.DM(joint.anchor)
                    angle = angle + joint.direction[0] * displacement
                    origin = anchor - planar_rotation(angle) @ ca.DM(joint.anchor)
                    anchors[joint.dof] = anchor
            origins.append(origin)
            angles.append(angle)
        return _Frames(origins=origins, angles=angles, leg_roots=anchors)

    def _foot(
        self, frames: _Frames, body: int, offset: tuple[float, float], hip_dof: int | None
    ) -> FootKinematics:
        position = frames.origins[body] + planar_rotation(frames.angles[body]) @ ca.DM(offset)
        jacobian = ca.jacobian(position, self.q)
        velocity = jacobian @ self.qd
        return FootKinematics(
            position=position,
            velocity=velocity,
            jacobian=jacobian,
            jacobian_dot_qd=ca.jacobian(velocity, self.q) @ self.qd,
            hip_position=frames.origins[body] if hip_dof is None else frames.leg_roots[hip_dof],
        )

    @cached_property
    def functions(self) -> dict[str, ca.Function]:
        """The expressions as CasADi Functions of (q, qd), for evaluation or code generation."""
        q, qd = self.q, self.qd
        out = {
            "mass_matrix": ca.Function("mass_matrix", [q], [self.D], ["q"], ["D"]),
            "bias": ca.Function("bias", [q, qd], [self.H], ["q", "qd"], ["H"]),
            "energy": ca.Function(
                "energy",
                [q, qd],
                [self.kinetic_energy, self.potential_energy],
                ["q", "qd"],
                ["kinetic", "potential"],
            ),
            "com": ca.Function("com", [q], [self.com], ["q"], ["com"]),
        }
        for name, foot in self.feet.items():
            out[f"{name}_foot"] = ca.Function(
                f"{name}_foot",
                [q, qd],
                [foot.position, foot.velocity, foot.jacobian, foot.jacobian_dot_qd],
                ["q", "qd"],
                ["position", "velocity", "jacobian", "jacobian_dot_qd"],
            )
        return out
