"""Video panels say what they show: policy, gait, controller, mu and time."""

from __future__ import annotations

import numpy as np

from evaluation.rollouts import Rollout
from evaluation.video import caption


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
