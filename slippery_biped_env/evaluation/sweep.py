"""The sweep: a grid of agent x controller x gait x friction x seed, expanded into episodes.

A :class:`Sweep` is plain data (it is saved as ``sweep.json`` in the run folder, which is how a
rerun knows what is missing); :meth:`Sweep.episodes` expands it against the resolved agents. The
references run every gait of their family in the sweep under every controller of the sweep;
each shipped agent runs its own gait and controller, the ones it was trained with. Every episode
has the same friction grid and seeds.

Two scenarios say what the friction of an episode means:

* ``uniform`` (the default): mu everywhere;
* ``transitions``: an unannounced change of surface. Dry ground (mu = 1.0) with one ice patch of
  the grid's mu, :data:`PATCH_LENGTH_M` long, starting at a distance from the first stance foot
  drawn per seed from :data:`PATCH_START_RANGE_M` (the same for every policy), then dry ground
  again.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from slippery_biped_env.envs import EPISODE_SECONDS, LATEST_ENV_ID
from slippery_biped_env.envs.backend import BACKENDS
from slippery_biped_env.evaluation.policies import REFERENCE_CONTROLLERS, Candidate
from slippery_biped_env.gait.adaptive import family_and_speed
from slippery_biped_env.gait.library import load_gait
from slippery_biped_env.metrics import STEADY_AFTER_S

__all__ = [
    "PATCH_LENGTH_M",
    "PATCH_START_RANGE_M",
    "SCENARIOS",
    "TRANSITION_GROUND_MU",
    "EpisodeSpec",
    "Sweep",
    "frozen_kwargs",
    "patch_start_m",
]

#: What an episode's friction means (see the module docstring).
SCENARIOS = ("uniform", "transitions")
#: The transitions scenario: the ground around the patch, the patch's length and the range of
#: its start (m from the first stance foot).
TRANSITION_GROUND_MU = 1.0
PATCH_LENGTH_M = 2.0
PATCH_START_RANGE_M = (1.0, 3.0)


def patch_start_m(seed: int) -> float:
    """Where the ice patch of the transitions episode with this seed starts, m (drawn from a
    generator of its own, so every policy meets the same patch)."""
    return float(np.random.default_rng([seed, 2718]).uniform(*PATCH_START_RANGE_M))


def frozen_kwargs(kwargs: dict[str, Any]) -> tuple[tuple[str, Any], ...]:
    """Keyword arguments as a sorted tuple of pairs (lists become tuples): hashable, comparable."""

    def freeze(value: Any) -> Any:
        if isinstance(value, (list, tuple)):
            return tuple(freeze(v) for v in value)
        return value

    return tuple(sorted((k, freeze(v)) for k, v in kwargs.items()))


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode to run: who, on which gait and ground, from which seed, in which env."""

    agent: str
    controller: str
    gait: str
    mu: float
    seed: int
    speed_mps: float  # the gait's nominal speed
    env_kwargs: tuple[tuple[str, Any], ...]  # gym.make keyword arguments, less friction
    env_id: str = LATEST_ENV_ID
    #: The friction around the episode's patch (the transitions scenario); None: mu everywhere.
    ground_mu: float | None = None

    @property
    def reset_mu(self) -> float:
        """The friction the env is reset with (the ground's; a patch is in ``env_kwargs``)."""
        return self.mu if self.ground_mu is None else self.ground_mu

    @property
    def patch(self) -> tuple[float, float] | None:
        """(start, end) of the episode's patch, m, or None."""
        patches = dict(self.env_kwargs).get("friction_patches")
        if self.ground_mu is None or not patches:
            return None
        return float(patches[0][0]), float(patches[0][1])

    @property
    def key(self) -> tuple[str, str, str, float, int]:
        """What identifies the episode (the same as :attr:`EpisodeResult.key`)."""
        return (self.agent, self.controller, self.gait, self.mu, self.seed)

    @property
    def config(self) -> tuple[Any, ...]:
        """Episodes of one config differ only by seed: one chunk of work."""
        return (self.agent, self.mu, self.env_id, self.env_kwargs)


@dataclass(frozen=True)
class Sweep:
    """The grid, and the episode settings every episode shares.

    ``transient_seconds``: the start of each episode left out of MCOT+ and slip per step, which
    are taken over the steady window from there to the episode's end.
    """

    agents: tuple[str, ...]
    controllers: tuple[str, ...]
    gaits: tuple[str, ...]
    mu_grid: tuple[float, ...]
    seeds: tuple[int, ...]
    episode_seconds: float = EPISODE_SECONDS
    transient_seconds: float = STEADY_AFTER_S
    #: the env's ``physics`` argument for every episode (a name of ``envs.backend.BACKENDS``)
    physics: str = "hybrid"
    #: what an episode's friction means: a name of :data:`SCENARIOS`
    scenario: str = "uniform"

    def __post_init__(self) -> None:
        if not self.agents:
            raise ValueError("--agents: no agent to evaluate")
        for name, values in (("--controllers", self.controllers), ("--gaits", self.gaits)):
            if not values:
                raise ValueError(f"{name} is empty")
            if len(set(values)) != len(values):
                raise ValueError(f"{name} repeats a value: {', '.join(values)}")
        for controller in self.controllers:
            if controller not in REFERENCE_CONTROLLERS:
                raise ValueError(
                    f"--controllers: unknown controller {controller!r}: "
                    f"choose from {', '.join(REFERENCE_CONTROLLERS)}"
                )
        if self.scenario not in SCENARIOS:
            raise ValueError(
                f"--scenario: unknown scenario {self.scenario!r}: choose from "
                f"{', '.join(SCENARIOS)}"
            )
        if self.physics not in BACKENDS:
            raise ValueError(
                f"--physics: unknown backend {self.physics!r}: choose from {', '.join(BACKENDS)}"
            )
        if not self.mu_grid:
            raise ValueError("--mu: the friction grid is empty")
        for mu in self.mu_grid:
            if not (isinstance(mu, float) and math.isfinite(mu) and 0 < mu <= 10):
                raise ValueError(f"--mu: friction {mu!r} is not a number in (0, 10]")
        if len(set(self.mu_grid)) != len(self.mu_grid):
            raise ValueError(f"--mu repeats a value: {self.mu_grid}")
        if not self.seeds or any(not isinstance(s, int) or s < 0 for s in self.seeds):
            raise ValueError(f"--seeds: need one or more non-negative seeds, not {self.seeds}")
        if len(set(self.seeds)) != len(self.seeds):
            raise ValueError(f"seeds repeat: {self.seeds}")
        if not (math.isfinite(self.episode_seconds) and self.episode_seconds > 0):
            raise ValueError(f"--episode-seconds must be positive, not {self.episode_seconds}")
        if not (0 <= self.transient_seconds < self.episode_seconds):
            raise ValueError(
                f"--transient-seconds must be in [0, {self.episode_seconds}) (the episode's "
                f"length), not {self.transient_seconds}"
            )

    def episodes(self, candidates: list[Candidate]) -> list[EpisodeSpec]:
        """Every episode of the grid for these agents, sorted by key.

        Raises ValueError for an unloadable gait, or a reference with no gait of its family.
        """
        if [c.name for c in candidates] != list(self.agents):
            raise ValueError("the candidates are not the sweep's agents")
        families, speeds = {}, {}
        for name in self.gaits:
            families[name], speeds[name] = family_and_speed(name)  # ValueError: unknown
        runs: list[tuple[str, str, str, float, dict[str, Any], str]] = []
        for candidate in candidates:
            if candidate.reference:
                gaits = [g for g in self.gaits if families[g] == candidate.family]
                if not gaits:
                    raise ValueError(
                        f"{candidate.name} has no {candidate.family} gait in --gaits "
                        f"({', '.join(self.gaits)})"
                    )
                for gait in gaits:
                    for controller in self.controllers:
                        kwargs = {
                            **candidate.env_kwargs,
                            "gait": gait,
                            "reference_controller": controller,
                        }
                        runs.append(
                            (candidate.name, controller, gait, speeds[gait], kwargs, LATEST_ENV_ID)
                        )
            else:
                own = load_gait(candidate.gait)
                runs.append(
                    (
                        candidate.name,
                        candidate.controller,
                        own.name,
                        own.speed_mps,
                        candidate.env_kwargs,
                        candidate.env_id,
                    )
                )
        specs = [
            EpisodeSpec(
                agent,
                controller,
                gait,
                mu,
                seed,
                speed,
                frozen_kwargs({**kwargs, **self._ground(mu, seed), "physics": self.physics}),
                env_id,
                ground_mu=None if self.scenario == "uniform" else TRANSITION_GROUND_MU,
            )
            for agent, controller, gait, speed, kwargs, env_id in runs
            for mu in self.mu_grid
            for seed in self.seeds
        ]
        keys = [s.key for s in specs]
        if len(set(keys)) != len(keys):
            raise ValueError("two episodes of the sweep share agent, controller, gait, mu and seed")
        return sorted(specs, key=lambda s: s.key)

    def _ground(self, mu: float, seed: int) -> dict[str, Any]:
        """The env keyword arguments that lay out the episode's ground (none when uniform)."""
        if self.scenario == "uniform":
            return {}
        start = patch_start_m(seed)
        return {"friction_patches": ((start, start + PATCH_LENGTH_M, mu),)}

    def to_dict(self) -> dict[str, Any]:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Sweep:
        fields_: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in data.items()
        }
        return cls(**fields_)
