"""Video panels say what they show: policy, gait, controller, mu and time."""

from __future__ import annotations

import numpy as np

from slippery_biped_env.evaluation.rollouts import Rollout
from slippery_biped_env.evaluation.video import caption, panels


def test_each_panel_is_captioned_and_the_caption_changes_with_time():
    frame = np.full((120, 240, 3), 200, dtype=np.uint8)
    rollout = Rollout("slippery-0.30", "pd", 0.1, 0.01, np.zeros((4, 5)), agent="residual-ppo")
    assert rollout.label == "residual-ppo: slippery-0.30, pd, mu = 0.1"
    early = caption(frame, f"{rollout.label}, t = 0.00 s")
    late = caption(frame, f"{rollout.label}, t = 1.00 s")
    assert early.shape == frame.shape
    assert (early[:10] != frame[:10]).any()  # text on a band along the top
    np.testing.assert_array_equal(early[40:], frame[40:])  # the picture below is untouched
    assert (early != late).any()


def test_the_video_frame_names_each_panels_policy_mu_and_time():
    """The frame write_video encodes, from synthetic frames (no MuJoCo rendering): panels side by
    side, each captioned with its own rollout's policy, gait, controller, mu and frame time; one
    that ended early holds its last frame and time."""
    shape = (96, 320, 3)
    left = Rollout("slippery-0.30", "pd", 0.1, 0.01, np.zeros((4, 5)), agent="residual-ppo")
    right = Rollout("sticky-0.30", "io", 0.5, 0.01, np.zeros((4, 5)), agent="reference")
    left.frames = [np.full(shape, 90 + 10 * k, dtype=np.uint8) for k in range(3)]
    left.frame_time_s = [0.0, 0.04, 0.08]
    right.frames = [np.full(shape, 160, dtype=np.uint8)]
    right.frame_time_s = [0.0]

    frame = panels([left, right], 2, fps=25.0)
    assert frame.shape == (96, 640, 3)
    expected = [
        (frame[:, :320], left.frames[2], "residual-ppo: slippery-0.30, pd, mu = 0.1, t = 0.08 s"),
        (frame[:, 320:], right.frames[0], "reference: sticky-0.30, io, mu = 0.5, t = 0.00 s"),
    ]
    for panel, unlabelled, text in expected:
        np.testing.assert_array_equal(panel, caption(unlabelled, text))
        assert (panel[:10] != unlabelled[:10]).any()  # the label's band and text
        np.testing.assert_array_equal(panel[40:], unlabelled[40:])
    other_time = caption(left.frames[2], "residual-ppo: slippery-0.30, pd, mu = 0.1, t = 0.04 s")
    assert (frame[:40, :320] != other_time[:40]).any()  # the time shown is the frame's own
