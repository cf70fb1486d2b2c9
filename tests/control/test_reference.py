"""The numeric reference controller equals the one fused into the hybrid simulator."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import slippery_biped_env  # noqa: F401  (registers the env)
from slippery_biped_env.control.reference import ReferenceTorque


@pytest.mark.filterwarnings("ignore:.*is out of date")  # (v0: the continuous, fused reference)
@pytest.mark.parametrize("controller", ["pd", "io"])
def test_reference_torque_matches_the_simulator_in_stick_and_slip(controller):
    env = gym.make("SlipperyBiped-v0", reference_controller=controller, friction=0.1)
    env.reset(seed=0)
    sim = env.unwrapped._backend.simulator
    reference = ReferenceTorque(sim.biped, sim.controller, sim.controller_parameters)
    seen = set()
    for _ in range(40):
        _, _, terminated, _, info = env.step(np.zeros(4))
        assert not terminated
        kind = sim.domain.kind
        if kind not in ("stick", "slip"):
            continue
        seen.add(kind)
        foot = sim.biped.evaluate(sim.q, sim.qd).feet[sim.stance_leg]
        sigma = 1.0 if foot.velocity[0] >= 0 else -1.0
        torque = reference(sim.stance_leg, sim.q, sim.qd, sim.mu, kind, sigma)
        np.testing.assert_allclose(
            np.clip(torque, -40, 40), info["reference_torque"], rtol=0, atol=1e-9
        )
    assert seen == {"stick", "slip"}  # both domains' dynamics were checked (IO inverts them)
    env.close()


def test_bad_parameter_count_is_named(amber):
    from slippery_biped_env.hybrid import PassiveController

    with pytest.raises(ValueError, match="parameters"):
        ReferenceTorque(amber, PassiveController(), np.zeros(3))
