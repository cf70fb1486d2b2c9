"""Read a planar kinematic-tree biped out of a compiled ``MjModel``.

The symbolic dynamics must not repeat a single number of the robot: masses, inertias, body offsets,
joint axes, armature, gravity and actuation are read here from MuJoCo's compiled model, and checked
to describe motion in the sagittal (x-z) plane, rotations about the world y axis. Any MJCF tree of
slide and hinge joints with two point-foot sites passes; anything else is rejected with an error
that names the offending element, because a silently wrong model would poison every later result.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["Leg", "ModelError", "PlanarBody", "PlanarJoint", "PlanarTree"]

_TOL = 1e-9


class ModelError(ValueError):
    """The MJCF model is not a planar kinematic tree that this package can handle."""


@dataclass(frozen=True)
class PlanarJoint:
    """One degree of freedom: a slide along a direction of the x-z plane, or a hinge about +-y.

    ``direction`` is the slide's unit axis (x, z) in the body frame, or for a hinge the sign of its
    axis along y (+1 or -1). ``anchor`` is the hinge point in the body frame (x, z).
    ``reference`` is MuJoCo's ``qpos0``: the joint displacement is ``q - reference``.
    """

    name: str
    dof: int
    kind: str  # "slide" or "hinge"
    direction: tuple[float, ...]
    anchor: tuple[float, float]
    reference: float
    armature: float
    limited: bool
    range: tuple[float, float]


@dataclass(frozen=True)
class PlanarBody:
    """A rigid link: its pose relative to the parent, its joints, and its planar inertia."""

    name: str
    parent: int  # index into PlanarTree.bodies, -1 for the world
    offset: tuple[float, float]  # body origin in the parent frame (x, z), m
    angle: float  # rotation about +y relative to the parent at q = reference, rad
    joints: tuple[PlanarJoint, ...]
    mass: float  # kg
    com: tuple[float, float]  # centre of mass in the body frame (x, z), m
    inertia_yy: float  # about the centre of mass, kg m^2


@dataclass(frozen=True)
class Leg:
    """One leg: its point foot and the dofs between the shared base and the foot.

    ``dofs`` run from the hip down to the foot; ``actuators[i]`` drives ``dofs[i]`` (or is -1 when
    that dof is passive). A leg may have no dofs: a contact point on the base itself (the end of a
    rod, say), which is how single-body test cases such as the Painleve rod load.
    """

    name: str
    site: str
    body: int  # body that carries the foot site
    foot_offset: tuple[float, float]  # site position in that body's frame (x, z), m
    dofs: tuple[int, ...]
    actuators: tuple[int, ...]


@dataclass(frozen=True)
class PlanarTree:
    """Everything the planar rigid-body dynamics needs, as read from one ``MjModel``."""

    bodies: tuple[PlanarBody, ...]
    nv: int
    gravity: tuple[float, float]  # (g_x, g_z), m/s^2
    actuation: np.ndarray  # B, nv x nu: generalised force per unit actuator control
    torque_limits: np.ndarray  # nu x 2, lower and upper actuator force, N m
    base_dofs: tuple[int, ...]  # dofs shared by both legs (the floating base), in dof order
    legs: tuple[Leg, Leg]
    dof_names: tuple[str, ...]
    actuator_names: tuple[str, ...]

    @property
    def total_mass(self) -> float:
        return float(sum(body.mass for body in self.bodies))

    def leg(self, name: str) -> Leg:
        for leg in self.legs:
            if leg.name == name:
                return leg
        raise KeyError(f"no leg named {name!r}; the legs are {[leg.name for leg in self.legs]}")

    @classmethod
    def from_mjmodel(
        cls,
        model: mujoco.MjModel,
        foot_sites: tuple[str, str] = ("left_foot", "right_foot"),
        leg_names: tuple[str, str] = ("left", "right"),
    ) -> PlanarTree:
        """Extract and validate the planar tree; ``foot_sites`` name the two point feet."""
        _check_model_options(model)
        bodies = tuple(_read_body(model, b) for b in range(1, model.nbody))
        dof_names = tuple(_dof_name(model, j) for j in range(model.njnt))
        actuation, limits, act_of_dof = _read_actuation(model)
        chains = [_chain_to_site(model, site) for site in foot_sites]
        shared = set(chains[0]) & set(chains[1])
        legs = []
        for name, site, chain in zip(leg_names, foot_sites, chains, strict=True):
            site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
            own = tuple(d for d in chain if d not in shared)
            legs.append(
                Leg(
                    name=name,
                    site=site,
                    body=int(model.site_bodyid[site_id]) - 1,
                    foot_offset=_xz(model.site_pos[site_id]),
                    dofs=own,
                    actuators=tuple(act_of_dof.get(d, -1) for d in own),
                )
            )
        if len(legs[0].dofs) != len(legs[1].dofs):
            raise ModelError("the two legs must have the same number of joints")
        return cls(
            bodies=bodies,
            nv=model.nv,
            gravity=(float(model.opt.gravity[0]), float(model.opt.gravity[2])),
            actuation=actuation,
            torque_limits=limits,
            base_dofs=tuple(d for d in chains[0] if d in shared),
            legs=(legs[0], legs[1]),
            dof_names=dof_names,
            actuator_names=tuple(
                mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"actuator{a}"
                for a in range(model.nu)
            ),
        )


def _xz(vector: np.ndarray) -> tuple[float, float]:
    return (float(vector[0]), float(vector[2]))


def _check_model_options(model: mujoco.MjModel) -> None:
    if model.nq != model.nv or model.nq != model.njnt:
        raise ModelError("every joint must be a slide or a hinge (one dof, nq == nv == njnt)")
    if abs(model.opt.gravity[1]) > _TOL:
        raise ModelError("gravity must lie in the x-z plane")
    for name, values in (
        ("dof_damping", model.dof_damping),
        ("dof_frictionloss", model.dof_frictionloss),
        ("jnt_stiffness", model.jnt_stiffness),
    ):
        if np.any(np.abs(values) > 0):
            raise ModelError(f"{name} must be zero: passive joint forces are not part of the model")
    if model.neq or model.ntendon:
        raise ModelError("equality constraints and tendons are not supported")


def _y_rotation_angle(quat: np.ndarray, what: str) -> float:
    """The angle of a quaternion that must be a pure rotation about y."""
    w, x, y, z = quat
    if abs(x) > _TOL or abs(z) > _TOL:
        raise ModelError(f"{what} is rotated out of the x-z plane (quaternion {list(quat)})")
    return float(2.0 * np.arctan2(y, w))


def _read_joint(model: mujoco.MjModel, j: int) -> PlanarJoint:
    name = _dof_name(model, j)
    axis = np.asarray(model.jnt_axis[j])
    kind_id = model.jnt_type[j]
    direction: tuple[float, ...]
    if kind_id == mujoco.mjtJoint.mjJNT_SLIDE:
        if abs(axis[1]) > _TOL:
            raise ModelError(f"slide joint {name!r} has an axis out of the x-z plane")
        kind, direction = "slide", _xz(axis)
    elif kind_id == mujoco.mjtJoint.mjJNT_HINGE:
        if abs(axis[0]) > _TOL or abs(axis[2]) > _TOL:
            raise ModelError(f"hinge joint {name!r} must turn about the y axis, not {list(axis)}")
        kind, direction = "hinge", (float(np.sign(axis[1])),)
    else:
        raise ModelError(f"joint {name!r} is not a slide or a hinge")
    return PlanarJoint(
        name=name,
        dof=int(model.jnt_dofadr[j]),
        kind=kind,
        direction=direction,
        anchor=_xz(model.jnt_pos[j]),
        reference=float(model.qpos0[model.jnt_qposadr[j]]),
        armature=float(model.dof_armature[model.jnt_dofadr[j]]),
        limited=bool(model.jnt_limited[j]),
        range=(float(model.jnt_range[j][0]), float(model.jnt_range[j][1])),
    )


def _read_body(model: mujoco.MjModel, b: int) -> PlanarBody:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
    flat_rotation = np.zeros(9)
    mujoco.mju_quat2Mat(flat_rotation, model.body_iquat[b])
    rotation = flat_rotation.reshape(3, 3)
    inertia = rotation @ np.diag(model.body_inertia[b]) @ rotation.T
    if abs(inertia[0, 1]) > _TOL or abs(inertia[1, 2]) > _TOL:
        raise ModelError(f"body {name!r}: y must be a principal axis of inertia for planar motion")
    joints = tuple(
        _read_joint(model, j)
        for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
    )
    return PlanarBody(
        name=name,
        parent=int(model.body_parentid[b]) - 1,
        offset=_xz(model.body_pos[b]),
        angle=_y_rotation_angle(model.body_quat[b], f"body {name!r}"),
        joints=joints,
        mass=float(model.body_mass[b]),
        com=_xz(model.body_ipos[b]),
        inertia_yy=float(inertia[1, 1]),
    )


def _dof_name(model: mujoco.MjModel, j: int) -> str:
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"


def _read_actuation(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, dict[int, int]]:
    """B (nv x nu), torque limits (nu x 2) and the actuator of each driven dof."""
    actuation = np.zeros((model.nv, model.nu))
    limits = np.zeros((model.nu, 2))
    act_of_dof: dict[int, int] = {}
    for a in range(model.nu):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"actuator{a}"
        is_motor = (
            model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
            and model.actuator_dyntype[a] == mujoco.mjtDyn.mjDYN_NONE
            and model.actuator_gaintype[a] == mujoco.mjtGain.mjGAIN_FIXED
            and model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_NONE
            and model.actuator_gainprm[a][0] == 1.0
        )
        if not is_motor:
            raise ModelError(f"actuator {name!r} must be a plain joint motor")
        gear = float(model.actuator_gear[a][0])
        dof = int(model.jnt_dofadr[model.actuator_trnid[a][0]])
        if dof in act_of_dof:
            raise ModelError(f"actuator {name!r} drives a joint that another actuator drives")
        actuation[dof, a] = gear
        act_of_dof[dof] = a
        if not model.actuator_ctrllimited[a]:
            raise ModelError(f"actuator {name!r} must have a ctrlrange (the torque limit)")
        limits[a] = np.sort(gear * np.asarray(model.actuator_ctrlrange[a]))
        if model.actuator_forcelimited[a]:
            limits[a] = np.clip(limits[a], *model.actuator_forcerange[a])
    return actuation, limits, act_of_dof


def _chain_to_site(model: mujoco.MjModel, site: str) -> tuple[int, ...]:
    """The dofs from the root down to a site's body, in root-to-site order."""
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if site_id < 0:
        raise ModelError(f"the model has no site named {site!r} (a point foot)")
    chain: list[int] = []
    body = int(model.site_bodyid[site_id])
    while body > 0:
        start, count = model.body_jntadr[body], model.body_jntnum[body]
        chain[:0] = [int(model.jnt_dofadr[j]) for j in range(start, start + count)]
        body = int(model.body_parentid[body])
    return tuple(chain)
