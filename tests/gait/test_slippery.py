"""The slippery gait: planned slip, the designed edge sequence, and the paper's claims (reduced)."""

from __future__ import annotations

import numpy as np
import pytest

from slippery_biped_env.control import InputOutputLinearizing
from slippery_biped_env.gait import PAPER_SPEEDS_MPS, GaitProblem, load_gait, solve_gait
from slippery_biped_env.gait.reproduction import reproduce, walk
from slippery_biped_env.hybrid import Domain, HybridSimulator

SLIPPERY = [f"slippery-{speed:.2f}" for speed in PAPER_SPEEDS_MPS]


def test_a_coarse_slippery_optimisation_converges_and_closes(amber):
    problem = GaitProblem.slippery(0.30, intervals=(8, 16))
    gait = solve_gait(problem, biped=amber, verbose=False)
    assert gait.solver["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert gait.domains == (Domain.SLIP_FORWARD, Domain.STICK)
    slip = gait.orbit[0]
    foot_x = [
        amber.evaluate(q, qd).feet["left"].position[0]
        for q, qd in zip(slip.q, slip.qd, strict=True)
    ]
    assert foot_x[-1] - foot_x[0] == pytest.approx(0.03, abs=1e-6)
    alpha, p0, p1 = gait.controller_gait()
    sim = HybridSimulator(
        amber, InputOutputLinearizing(alpha, p0, p1, epsilon=gait.epsilon), friction=gait.design_mu
    )
    sim.reset_at_touchdown(*gait.pre_impact, gait.stance_leg)
    events = list(sim.events)
    while sum(e.is_impact for e in events) < 2 and sim.time < 3:
        events += sim.advance(0.01).events
    assert [e.edge for e in events] == ["I:0->s", "s->0", "I:0->s"]
    final = events[-1]  # the next touchdown, with the other leg in stance
    now, then = amber.labellings[final.stance_before], amber.labellings[gait.stance_leg]
    after = np.concatenate([now.to_stance(final.q_before)[1:], now.to_stance(final.qd_before)])
    q0, qd0 = gait.pre_impact
    start = np.concatenate([then.to_stance(q0)[1:], then.to_stance(qd0)])
    assert np.max(np.abs(after - start)) < 5e-3  # coarse mesh: ~1e-4 takes 32 intervals


@pytest.fixture(scope="module")
def io_simulator(amber):
    gait = load_gait("slippery-0.30")
    alpha, p0, p1 = gait.controller_gait()
    controller = InputOutputLinearizing(alpha, p0, p1, epsilon=gait.epsilon)
    return HybridSimulator(amber, controller, friction=gait.design_mu), controller


@pytest.mark.parametrize("name", SLIPPERY)
def test_shipped_slippery_gaits_slip_and_walk_on_any_ground(io_simulator, name):
    sim, controller = io_simulator
    gait = load_gait(name)
    sim.controller_parameters = controller.parameters_for(*gait.controller_gait())
    on_ice = walk(sim, gait, gait.design_mu, 50)
    assert not on_ice.fell, on_ice.reason
    slips = [step.slip_distance for step in on_ice.steps]
    assert min(slips) >= 0.01 and max(slips) <= 0.06
    assert np.mean(slips[-10:]) == pytest.approx(0.03, abs=0.003)  # per step, impact to impact
    assert all(step.edges[-1] == "I:0->s" for step in on_ice.steps)
    on_dry = walk(sim, gait, 1.0, 50)
    assert not on_dry.fell, on_dry.reason
    stability = gait.analysis["stability"]["io"]
    assert stability["converged"] and stability["max_multiplier"] < 1.0


def test_reduced_reproduction_sticky_falls_where_slippery_walks():
    table = reproduce(steps=8, sweep=(0.1, 1.0), convergence_steps=8, progress=False)
    verdicts = {row["claim"]: row["holds"] for row in table.rows}
    assert verdicts["sticky gait on slippery ground (mu = 0.1) fails to walk"] == "yes"
    assert verdicts["slippery gait walks on slippery ground (mu = 0.1)"] == "yes"
    assert verdicts["slippery gait walks on sticky ground (mu = 1.0)"] == "yes"
    assert "| claim | paper | simulation | holds |" in table.markdown()


def test_reduced_reproduction_reports_the_claims_both_ways_under_a_sampled_controller():
    table = reproduce(
        steps=8, sweep=(0.1, 1.0), convergence_steps=8, progress=False, reference_rate=1000.0
    )
    rows = {row["claim"]: row for row in table.rows}
    for claim in (
        "sticky gait on slippery ground (mu = 0.1) fails to walk",
        "slippery gait walks on slippery ground (mu = 0.1)",
        "slippery gait walks on sticky ground (mu = 1.0)",
    ):
        assert rows[claim]["holds"] == rows[claim]["holds_sampled"] == "yes"
    # the continuous IO law stops the sticky gait with a physics fault; sampled, it falls
    assert "fall" in rows["sticky gait on slippery ground (mu = 0.1) fails to walk"]["sampled"]
    assert table.settings["reference_rate_hz"] == 1000.0
    assert "| sampled at 1000 Hz | holds |" in table.markdown()
    assert {walk.controller for walk in table.walks} == {"io", "io@1000Hz"}
    with pytest.raises(ValueError, match="reference_rate"):
        reproduce(steps=2, sweep=(), reference_rate=-5.0, progress=False)
