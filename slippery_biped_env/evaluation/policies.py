"""What the harness evaluates: the two reference controllers and the shipped agents, by name.

The references are the env itself with a zero residual: ``reference-sticky`` runs the sticky gaits,
``reference-slippery`` the slippery ones, each under the PD and the IO-linearising controller.
Shipped agents come from :func:`slippery_biped_env.agents.shipped_agents` (imported lazily: without
the ``agents`` package or its checkpoints the list is empty and the harness runs the references
alone); each is evaluated in the env it was trained in, only the friction changes. So is any other
exported policy, named by its folder (a training run's ``policy/``, for example
``--agents runs/mine/policy``).
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from slippery_biped_env.control import REFERENCE_CONTROLLERS  # what the references run under
from slippery_biped_env.envs import LATEST_ENV_ID
from slippery_biped_env.envs.slippery_biped import SlipperyBipedEnv
from slippery_biped_env.gait.library import FAMILIES
from slippery_biped_env.policy import Policy, ReferencePolicy

__all__ = [
    "ADAPTIVE_REFERENCES",
    "REFERENCE_AGENTS",
    "REFERENCE_CONTROLLERS",
    "Candidate",
    "Policy",
    "available_agents",
    "load_policy",
    "resolve_agents",
]

#: The adaptive references (``gait="adaptive-<speed>"``): on the robot's friction estimate, and
#: on the true mu (``adaptive_oracle=True``); they run the sweep's adaptive gaits.
ADAPTIVE_REFERENCES = {
    "reference-adaptive": {},
    "reference-adaptive-oracle": {"adaptive_oracle": True},
}
#: The reference agents: one per gait family (the family is the part after the dash), then the
#: adaptive ones.
REFERENCE_AGENTS = (*(f"reference-{family}" for family in FAMILIES), *ADAPTIVE_REFERENCES)
#: The reference on the slippery gaits: what a residual agent over a slippery gait is measured
#: against (a zero residual on its own gait).
SLIPPERY_REFERENCE = "reference-slippery"
_ENV_DEFAULTS = {
    name: parameter.default
    for name, parameter in inspect.signature(SlipperyBipedEnv.__init__).parameters.items()
    if parameter.default is not inspect.Parameter.empty
}


@dataclass(frozen=True)
class Candidate:
    """An evaluable agent: its name, whether it is a reference, and how its env is made.

    ``env_kwargs`` are the ``gym.make`` keyword arguments the agent runs with, less ``friction``
    (the sweep sets it) and, for the references, less ``gait`` and ``reference_controller``
    (the sweep varies them).
    """

    name: str
    reference: bool
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    checkpoint: Path | None = None
    env_id: str = LATEST_ENV_ID

    @property
    def family(self) -> str | None:
        """The gait family of a reference (``sticky``, ``slippery`` or ``adaptive``)."""
        if not self.reference:
            return None
        return "adaptive" if self.name in ADAPTIVE_REFERENCES else self.name.split("-", 1)[1]

    @property
    def gait(self) -> str:
        """A shipped agent's own gait."""
        return str(self.env_kwargs.get("gait", _ENV_DEFAULTS["gait"]))

    @property
    def controller(self) -> str:
        """A shipped agent's reference controller (``none`` when it commands torque alone)."""
        if self.env_kwargs.get("action_mode", _ENV_DEFAULTS["action_mode"]) == "torque":
            return "none"
        return str(
            self.env_kwargs.get("reference_controller", _ENV_DEFAULTS["reference_controller"])
        )


def _exported(name: str) -> Any | None:
    """The agent exported into the folder ``name``, or None (``name`` is no such folder)."""
    try:
        from slippery_biped_env.agents.exported import exported_agent
    except ImportError:
        return None
    folder = Path(name)
    return exported_agent(folder) if folder.is_dir() else None


def _candidate(agent: Any, name: str) -> Candidate:
    """The harness's view of an exported agent: its env's arguments less the friction."""
    kwargs = {k: v for k, v in dict(agent.env_kwargs).items() if k != "friction"}
    return Candidate(name, False, kwargs, Path(agent.path), agent.env_id)


def _shipped() -> list[Any]:
    """The ``agents`` package's shipped agents, or none when it (or its list) is not there."""
    try:
        from slippery_biped_env.agents import shipped_agents
    except ImportError:
        return []
    return list(shipped_agents())


def available_agents() -> list[Candidate]:
    """The references, then every shipped agent."""
    candidates = [
        Candidate(name, reference=True, env_kwargs=dict(ADAPTIVE_REFERENCES.get(name, {})))
        for name in REFERENCE_AGENTS
    ]
    candidates += [_candidate(agent, agent.name) for agent in _shipped()]
    return candidates


def resolve_agents(names: list[str] | None) -> list[Candidate]:
    """The candidates of these names (all when None), checked before any work starts.

    Raises ValueError naming an unknown agent, a duplicate, or a shipped agent whose checkpoint
    file is missing.
    """
    known = {c.name: c for c in available_agents()}
    if names is None:
        names = list(known)
    if len(set(names)) != len(names):
        raise ValueError(f"--agents names an agent twice: {', '.join(names)}")
    chosen = []
    for name in names:
        if name not in known and (exported := _exported(name)) is not None:
            known[name] = _candidate(exported, name)
        if name not in known:
            raise ValueError(
                f"unknown agent {name!r}: choose from {', '.join(known)}, or name the folder "
                "of an exported policy (a training run's policy/)"
            )
        candidate = known[name]
        if candidate.checkpoint is not None and not candidate.checkpoint.exists():
            raise ValueError(f"agent {name!r}: checkpoint {candidate.checkpoint} is missing")
        chosen.append(candidate)
    return chosen


def load_policy(agent: str, action_space: Any) -> Policy:
    """The policy of ``agent``, ready to ``predict`` (runs inside the worker processes)."""
    if agent in REFERENCE_AGENTS:
        return ReferencePolicy(int(np.prod(action_space.shape)))
    for shipped in _shipped():
        if shipped.name == agent:
            return shipped.load()
    if (exported := _exported(agent)) is not None:
        return exported.load()
    raise ValueError(f"unknown agent {agent!r}")
