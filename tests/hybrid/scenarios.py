"""Starting states and simulators shared by the hybrid-simulator tests."""

from __future__ import annotations

import numpy as np

from slippery_biped_env.dynamics import BipedDynamics
from slippery_biped_env.hybrid import HybridSimulator

#: A one-leg stance posture (stance order sk, sh, nsh, nsk, rad): swing leg tucked forward.
POSTURE = np.array([0.05, 0.05, -0.3, 0.7])
#: Stance leg reaching forward of the hip: on low friction the foot is pushed forward.
REACHING_POSTURE = np.array([0.0, -0.35, -0.3, 0.7])


def stance_state(
    biped: BipedDynamics,
    joints: np.ndarray,
    *,
    pitch: float = 0.0,
    stance_leg: str = "left",
    velocity: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(q, qd) in MuJoCo order with the stance foot at the origin.

    ``joints`` are the actuated joints in stance order; ``velocity`` is qd in stance order (zero
    by default).
    """
    labelling = biped.labellings[stance_leg]
    n_base = biped.n - len(joints)
    q_stance = np.concatenate([np.zeros(n_base), joints])
    q_stance[n_base - 1] = pitch
    q = labelling.to_mujoco(q_stance)
    foot = biped.evaluate(q, np.zeros(biped.n)).feet[stance_leg].position
    q[0] -= foot[0]
    q[1] -= foot[1]
    qd = np.zeros(biped.n) if velocity is None else labelling.to_mujoco(np.asarray(velocity))
    return q, qd


def run(sim: HybridSimulator, duration: float, period: float = 0.01, **kwargs) -> list:
    """Advance in control periods until ``duration`` or a fault; return all events."""
    events = []
    while sim.time < duration - 1e-12 and sim.fault is None:
        events += sim.advance(min(period, duration - sim.time), **kwargs).events
    return events


def energy_balance_error(sim: HybridSimulator, initial_energy: float) -> float:
    """E(t) - E(0) - (motor work - friction work - impact losses), J."""
    totals = sim.totals
    expected = totals["motor_work"] - totals["friction_work"] - totals["impact_loss"]
    return sum(sim.energy()) - initial_energy - expected
