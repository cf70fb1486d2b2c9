"""TensorBoard logging of how the training episodes walked: falls, MCOT+, speed, slip, endings.

SB3 logs returns and lengths; a walking agent is judged by other numbers. This callback reads the
summary that :class:`slippery_biped_env.agents.envs.EpisodeSummary` puts into each episode's last
``info`` and records, averaged over the episodes that ended since SB3 last wrote its logs:

* ``walking/fall_rate``, ``walking/fault_rate``, ``walking/walk_rate`` (survived at >= half the
  nominal speed), ``walking/speed_mps``, ``walking/mcot_plus`` (episodes that made progress),
  ``walking/slip_per_step_m``, ``walking/steps_walked``, ``walking/episode_s``;
* ``walking_by_mu/walk_rate_<band>`` and ``walking_by_mu/speed_mps_<band>``: the same split by
  the episode's friction (bands :data:`MU_BANDS`), so that learning at the low-friction edge is
  not hidden in an average dominated by dry ground;
* ``termination/<reason>``: the share of episodes that ended for each reason (``time_limit``
  for truncation), and ``termination_count/<reason>``: how many did since training began.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from slippery_biped_env.agents.envs import SUMMARY_KEY

__all__ = ["MU_BANDS", "WalkingMetricsCallback", "mu_band"]

#: Upper edges of the friction bands the walking metrics are split by (the last is open).
MU_BANDS = (0.1, 0.15, 0.3)

_AVERAGED = {
    "walking/speed_mps": "speed_mps",
    "walking/mcot_plus": "mcot_plus",
    "walking/slip_per_step_m": "slip_per_step_m",
    "walking/steps_walked": "steps_walked",
    "walking/episode_s": "duration_s",
}


class WalkingMetricsCallback(BaseCallback):
    """Logs the walking metrics of finished training episodes (see the module docstring)."""

    def __init__(self, verbose: int = 0):
        super().__init__(verbose)
        #: Episodes ended per reason since training began (``time_limit`` for truncations).
        self.termination_counts: Counter[str] = Counter()
        self._window: Counter[str] = Counter()  # the same, since SB3 last wrote its logs

    def _on_step(self) -> bool:
        for info, done in zip(self.locals["infos"], self.locals["dones"], strict=True):
            if done and SUMMARY_KEY in info:
                self.record_episode(info[SUMMARY_KEY])
        return True

    def record_episode(self, summary: dict[str, Any]) -> None:
        """Adds one episode's summary to the averages SB3 writes at its next log dump."""
        logger = self.logger
        if "walking/fall_rate" not in logger.name_to_value:  # written (and cleared) since
            self._window.clear()
        outcome = summary["outcome"]
        logger.record_mean("walking/fall_rate", float(outcome == "fall"))
        logger.record_mean("walking/fault_rate", float(outcome == "fault"))
        logger.record_mean("walking/walk_rate", float(summary["walking"]))
        for key, field in _AVERAGED.items():
            value = float(summary[field])
            if math.isfinite(value):
                logger.record_mean(key, value)
        band = mu_band(float(summary["mu"]))
        logger.record_mean(f"walking_by_mu/walk_rate_{band}", float(summary["walking"]))
        if math.isfinite(float(summary["speed_mps"])):
            logger.record_mean(f"walking_by_mu/speed_mps_{band}", float(summary["speed_mps"]))
        if "friction_band" in summary:  # (FrictionBands: the share each band actually got)
            for index in range(int(summary["friction_band_count"])):
                share = float(index == summary["friction_band"])
                logger.record_mean(f"friction_bands/share_{index}", share)
        reason = summary["termination_reason"] or "time_limit"
        self.termination_counts[reason] += 1
        self._window[reason] += 1
        episodes = sum(self._window.values())
        for seen, count in self.termination_counts.items():  # 0 too: every curve spans the run
            logger.record(f"termination/{seen}", self._window[seen] / episodes)
            logger.record(f"termination_count/{seen}", count)


def mu_band(mu: float) -> str:
    """The name of the :data:`MU_BANDS` band that holds ``mu``, e.g. ``"mu_0.10-0.15"``."""
    low = 0.0
    for high in MU_BANDS:
        if mu < high:
            return f"mu_{low:.2f}-{high:.2f}"
        low = high
    return f"mu_{low:.2f}-"
