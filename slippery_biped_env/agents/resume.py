"""Training that survives interruption: checkpoints at rollout boundaries, saved on a signal too.

A checkpoint is a folder ``<run>/checkpoints/step_<N>/`` with everything needed to go on as if
nothing had happened: SB3's ``model.zip`` (weights, optimiser state, step counter),
``vecnormalize.pkl`` (the observation and reward statistics), ``replay_buffer.pkl`` (off-policy
algorithms; only the newest checkpoint keeps one, they are large) and ``state.json`` (steps, wall
time so far, the commands that ran). A folder is written under a temporary name and renamed when
complete, so a checkpoint that exists is whole.

Checkpoints are taken when a rollout starts, i.e. after the previous one was collected and learned
from: the model, the statistics and the buffer then agree with the step counter, and a resumed run
collects exactly the rollouts the uninterrupted run would have (with new episodes: the envs start
afresh). SIGINT and SIGTERM only ask for a stop; the trainer saves at the next rollout start and
ends ``learn``. A second signal acts at once (the default handlers are back by then).

These files are SB3's own, so loading them unpickles: resume only runs you made yourself.
"""

from __future__ import annotations

import json
import signal
from collections.abc import Callable
from pathlib import Path
from types import FrameType
from typing import Any

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from slippery_biped_env.agents.builders import ALGORITHMS
from slippery_biped_env.atomic import staged_folder

__all__ = ["CheckpointCallback", "GracefulStop", "RunCheckpoints"]

MODEL_FILE, STATISTICS_FILE, BUFFER_FILE, STATE_FILE = (
    "model.zip",
    "vecnormalize.pkl",
    "replay_buffer.pkl",
    "state.json",
)


class GracefulStop:
    """Turns the first SIGINT or SIGTERM into a request (``requested`` holds its number) and puts
    the previous handlers back, so that a second signal acts as usual."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.requested: int | None = None
        self._previous: dict[int, Any] = {}

    def install(self) -> GracefulStop:
        for number in self.SIGNALS:
            self._previous[number] = signal.signal(number, self._handle)
        return self

    def restore(self) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)
        self._previous.clear()

    def _handle(self, number: int, frame: FrameType | None) -> None:
        self.requested = number
        self.restore()


class RunCheckpoints:
    """The checkpoints of one run, in ``folder`` (``<run>/checkpoints``)."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)

    def by_steps(self) -> dict[int, Path]:
        """The complete checkpoints (a state file written last), by their env steps, in order."""
        found = {
            int(path.name.removeprefix("step_")): path
            for path in self.folder.glob("step_*")
            if (path / STATE_FILE).is_file()
        }
        return dict(sorted(found.items()))

    def latest(self) -> Path | None:
        """The complete checkpoint with the most steps, or None."""
        return next(reversed(self.by_steps().values()), None)

    def save(self, model: BaseAlgorithm, state: dict[str, Any]) -> Path:
        """Saves ``model`` (with its VecNormalize and, if off-policy, replay buffer) and ``state``
        (JSON) at ``model.num_timesteps``; returns the checkpoint folder."""
        target = self.folder / f"step_{model.num_timesteps:012d}"
        with staged_folder(target) as staging:
            model.save(staging / MODEL_FILE)
            statistics = model.get_vec_normalize_env()
            if statistics is not None:
                statistics.save(str(staging / STATISTICS_FILE))
            off_policy = isinstance(model, OffPolicyAlgorithm)
            if isinstance(model, OffPolicyAlgorithm):
                model.save_replay_buffer(staging / BUFFER_FILE)
            state = {**state, "num_timesteps": model.num_timesteps}
            (staging / STATE_FILE).write_text(json.dumps(state, indent=2) + "\n")
        if off_policy:  # the newest buffer holds every older one's transitions
            for older in self.folder.glob(f"step_*/{BUFFER_FILE}"):
                if older.parent != target:
                    older.unlink()
        return target

    @staticmethod
    def state(checkpoint: Path) -> dict[str, Any]:
        return json.loads((Path(checkpoint) / STATE_FILE).read_text())

    @staticmethod
    def load(
        checkpoint: Path, algorithm: str, venv: VecEnv, *, device: str = "cpu", **kwargs: Any
    ) -> BaseAlgorithm:
        """The model of ``checkpoint`` on ``venv`` wrapped in the saved VecNormalize, with its
        replay buffer if it has one; ``kwargs`` go to SB3's ``load`` (e.g. ``tensorboard_log``)."""
        checkpoint = Path(checkpoint)
        env: VecEnv = venv
        if (checkpoint / STATISTICS_FILE).is_file():
            env = VecNormalize.load(str(checkpoint / STATISTICS_FILE), venv)
        model = ALGORITHMS[algorithm].load(
            checkpoint / MODEL_FILE, env=env, device=device, **kwargs
        )
        if isinstance(model, OffPolicyAlgorithm):
            if not (checkpoint / BUFFER_FILE).is_file():
                raise FileNotFoundError(f"{checkpoint} has no {BUFFER_FILE} to resume from")
            model.load_replay_buffer(checkpoint / BUFFER_FILE)
        return model


class CheckpointCallback(BaseCallback):
    """Saves a checkpoint at the first rollout start at least ``every_steps`` env steps after the
    last one, and when ``stop`` has been requested; then it ends training (``stopped``).

    ``state`` is called for the JSON state saved beside the model (wall time, commands).
    """

    def __init__(
        self,
        checkpoints: RunCheckpoints,
        every_steps: int,
        stop: GracefulStop,
        state: Callable[[], dict[str, Any]],
        last_saved_steps: int = 0,
    ):
        super().__init__()
        if every_steps < 1:
            raise ValueError(f"checkpoint interval must be at least 1 step, not {every_steps}")
        self.checkpoints, self.every_steps, self.stop, self._state = (
            checkpoints,
            every_steps,
            stop,
            state,
        )
        self.last_saved_steps = last_saved_steps
        self.stopped = False

    def _on_rollout_start(self) -> None:
        steps = self.model.num_timesteps
        due = steps - self.last_saved_steps >= self.every_steps
        if due or (self.stop.requested is not None and not self.stopped):
            if steps != self.last_saved_steps or self.checkpoints.latest() is None:
                self.save()
            self.stopped = self.stop.requested is not None

    def _on_step(self) -> bool:
        return not self.stopped

    def save(self) -> Path:
        path = self.checkpoints.save(self.model, self._state())
        self.last_saved_steps = self.model.num_timesteps
        return path
