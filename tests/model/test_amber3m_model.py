"""The shipped AMBER-3M MJCF against its documented parameters, and the model loader's errors."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from slippery_biped_env.dynamics import ModelError, PlanarTree
from slippery_biped_env.model import ROBOTS, load_model, model_path

# From shared parameters (public AMBER-3M URDF and NeuralGaits physicalparams.m).
TOTAL_MASS_KG = 21.5565
ARMATURE_KG_M2 = 5.1e-5 * (640 / 7) ** 2  # rotor inertia times gear ratio squared


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return load_model("amber3m")


def _body(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)


def test_total_mass(model):
    assert model.body_subtreemass[0] == pytest.approx(TOTAL_MASS_KG, abs=5e-5)


def test_link_parameters(model):
    torso = _body(model, "torso")
    assert model.body_mass[torso] == 13.0
    assert model.body_ipos[torso][2] == pytest.approx(0.21483)  # above the hip, not 0.28507
    assert model.body_inertia[torso][1] == pytest.approx(0.1940)
    for side in ("left", "right"):
        thigh, shin = _body(model, f"{side}_thigh"), _body(model, f"{side}_shin")
        assert model.body_mass[thigh] == pytest.approx(3.4261)
        assert model.body_ipos[thigh][2] == pytest.approx(-0.1494)
        assert model.body_inertia[thigh][1] == pytest.approx(0.0389)
        assert model.body_pos[shin][2] == pytest.approx(-0.4064)
        assert model.body_mass[shin] == pytest.approx(0.85216)
        assert model.body_ipos[shin][2] == pytest.approx(-0.171885)
        assert model.body_inertia[shin][1] == pytest.approx(0.019286025)
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{side}_foot")
        assert model.site_pos[site][2] == pytest.approx(-0.4667)


def test_standing_height_and_feet_on_the_ground(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    torso = _body(model, "torso")
    assert data.xpos[torso][2] + 0.4999 == pytest.approx(1.373, abs=1e-4)
    feet = [
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{s}_foot") for s in ("left", "right")
    ]
    np.testing.assert_allclose(data.site_xpos[feet, 2], 0.0, atol=1e-12)
    top = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "torso_top")
    assert data.site_xpos[top, 2] == pytest.approx(1.373, abs=1e-4)


def test_actuation_and_limits(model):
    tree = PlanarTree.from_mjmodel(model)
    np.testing.assert_allclose(tree.torque_limits, [[-40.0, 40.0]] * 4)
    for name in ("left_hip", "left_knee", "right_hip", "right_knee"):
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert model.dof_armature[model.jnt_dofadr[joint]] == pytest.approx(
            ARMATURE_KG_M2, abs=1e-4
        )
        expected = (-1.6, 1.6) if name.endswith("hip") else (-0.1, 1.5)
        np.testing.assert_allclose(model.jnt_range[joint], expected)
    assert np.all(model.dof_armature[:3] == 0.0)
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track") >= 0


def test_steps_under_random_controls_without_warnings(model):
    """Menagerie's check: a model stepped under random torques raises no MuJoCo warning."""
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(2000):
        data.ctrl[:] = rng.uniform(-40.0, 40.0, model.nu)
        mujoco.mj_step(model, data)
    assert np.all(data.warning.number == 0)
    assert np.all(np.isfinite(data.qpos))


def test_unknown_robot_is_named_in_the_error():
    with pytest.raises(ValueError, match=r"unknown robot 'amber4'.*amber3m"):
        model_path("amber4")
    assert set(ROBOTS) == {"amber3m"}


_PLANAR_TEMPLATE = """
<mujoco>
  <worldbody>
    <body name="torso" pos="0 0 1">
      {root}
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
      <body name="l" pos="0 0 0"><joint name="lh" axis="0 1 0" {extra}/>
        <inertial pos="0 0 -0.2" mass="1" diaginertia="1 1 1"/>
        <site name="left_foot" pos="0 0 -0.5"/>
      </body>
      <body name="r" pos="0 0 0"><joint name="rh" axis="0 1 0"/>
        <inertial pos="0 0 -0.2" mass="1" diaginertia="1 1 1"/>
        <site name="right_foot" pos="0 0 -0.5"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
_PLANAR_ROOT = (
    '<joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 0 1"/><joint axis="0 1 0"/>'
)


@pytest.mark.parametrize(
    ("root", "extra", "message"),
    [
        ('<freejoint name="float"/>', "", "slide or a hinge"),
        (_PLANAR_ROOT.replace('axis="0 1 0"', 'axis="1 0 0"'), "", "must turn about the y axis"),
        (_PLANAR_ROOT, 'damping="1"', "dof_damping must be zero"),
    ],
)
def test_non_planar_models_are_rejected_by_name(root, extra, message):
    model = mujoco.MjModel.from_xml_string(_PLANAR_TEMPLATE.format(root=root, extra=extra))
    with pytest.raises(ModelError, match=message):
        PlanarTree.from_mjmodel(model)


def test_missing_foot_site_is_named():
    model = mujoco.MjModel.from_xml_string(_PLANAR_TEMPLATE.format(root=_PLANAR_ROOT, extra=""))
    with pytest.raises(ModelError, match="no site named 'toe'"):
        PlanarTree.from_mjmodel(model, foot_sites=("left_foot", "toe"))
    tree = PlanarTree.from_mjmodel(model)
    assert tree.base_dofs == (0, 1, 2)
    assert [leg.dofs for leg in tree.legs] == [(3,), (4,)]
