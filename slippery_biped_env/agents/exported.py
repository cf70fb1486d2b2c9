"""Exported policies: safetensors weights plus a JSON config, loaded without unpickling.

SB3 saves models as zips whose parts are unpickled on load, and VecNormalize as a pickle; loading
either runs whatever code the file's author put in it. The shipped format holds nothing
executable. A folder holds:

* ``policy.safetensors``: the deterministic actor's tensors (``actor.<i>.weight|bias`` for layer
  ``i``);
* ``config.json``: what the policy is and how it was made: format and version, agent name,
  algorithm, env id and ``gym.make`` kwargs, observation and action spaces, the observation
  normalisation (VecNormalize's mean, var, epsilon and clip), the actor's layers and output stage,
  and the training record (command, steps, seed, wall time, hyperparameters, machine);
* ``card.md`` (:mod:`slippery_biped_env.agents.cards`).

:class:`ExportedPolicy` rebuilds the actor as plain torch modules and applies the normalisation
inside, computing exactly what SB3 computes (the same float64 normalisation, the same float32
layers), so its actions equal the SB3 model's deterministic actions. :func:`load_agent` refuses
pickle-bearing files (SB3's ``.zip``, ``.pkl``) from outside this package unless the caller passes
``allow_pickle=True``.
"""

from __future__ import annotations

import json
import pickle
import shutil
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save_file
from stable_baselines3 import PPO, SAC
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.common.vec_env import VecNormalize

from slippery_biped_env.agents.builders import ACTIVATIONS, WarmStartSAC
from slippery_biped_env.atomic import staged_folder
from slippery_biped_env.policy import Policy

__all__ = [
    "CARD_FILE",
    "CONFIG_FILE",
    "PACKAGE_DIR",
    "SHIPPED_DIR",
    "WEIGHTS_FILE",
    "ExportedPolicy",
    "SB3Agent",
    "ShippedAgent",
    "UnsafeCheckpointError",
    "export_policy",
    "exported_agent",
    "is_pickle_bearing",
    "load_agent",
    "load_policy",
    "load_sb3",
    "shipped_agents",
]

FORMAT, FORMAT_VERSION = "slippery-biped-policy", 1
CONFIG_FILE, WEIGHTS_FILE, CARD_FILE = "config.json", "policy.safetensors", "card.md"
#: This package's folder: files inside it came with the installation and are trusted.
PACKAGE_DIR = Path(__file__).resolve().parent
#: The shipped agents, one folder each: ``shipped/<name>/{config.json,policy.safetensors,card.md}``.
SHIPPED_DIR = PACKAGE_DIR / "shipped"
_PICKLE_SUFFIXES = (".zip", ".pkl", ".pickle", ".pt", ".pth", ".ckpt", ".joblib")


class UnsafeCheckpointError(ValueError):
    """A pickle-bearing file from outside the package, loaded without ``allow_pickle=True``."""


# --------------------------------------------------------------------------- export


def export_policy(
    model: BaseAlgorithm,
    folder: Path,
    *,
    name: str,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    training: Mapping[str, Any],
    vec_normalize: VecNormalize | None = None,
) -> Path:
    """Writes ``model``'s deterministic actor (and ``vec_normalize``'s observation statistics)
    into ``folder`` as ``policy.safetensors`` + ``config.json``; returns ``folder``.

    ``training`` is recorded as given (JSON types only): the command, steps, seed, wall time,
    hyperparameters. The folder is replaced as a whole, so a reader never sees half of it.
    """
    layers, modules, output = _actor_modules(model)
    tensors = {}
    for index, module in enumerate(modules):
        if isinstance(module, torch.nn.Linear):
            tensors[f"actor.{index}.weight"] = module.weight.detach().cpu().contiguous().clone()
            tensors[f"actor.{index}.bias"] = module.bias.detach().cpu().contiguous().clone()
    space: Any = model.action_space
    observations: Any = model.observation_space
    config = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "name": name,
        "algorithm": "sac" if isinstance(model, SAC) else "ppo",
        "env_id": env_id,
        "env_kwargs": _plain(env_kwargs),
        "observation_space": {"shape": list(observations.shape)},
        "action_space": {
            "shape": list(space.shape),
            "low": space.low.tolist(),
            "high": space.high.tolist(),
        },
        "observation_normalization": _normalization(vec_normalize),
        "network": {"layers": layers, "output": output},
        "training": _plain(training),
    }
    folder = Path(folder)
    with staged_folder(folder) as staging:
        save_file(tensors, str(staging / WEIGHTS_FILE), metadata={"format": FORMAT})
        (staging / CONFIG_FILE).write_text(json.dumps(config, indent=2) + "\n")
        if (folder / CARD_FILE).exists():  # a card written beside an earlier export stays
            shutil.copy2(folder / CARD_FILE, staging / CARD_FILE)
    return folder


def _actor_modules(model: BaseAlgorithm) -> tuple[list[dict[str, Any]], list[torch.nn.Module], str]:
    """(layer specs, the modules they describe, output stage) of the deterministic actor."""
    policy: Any = model.policy
    if isinstance(model, SAC):
        extractor, parts, output = (
            policy.actor.features_extractor,
            [policy.actor.latent_pi, policy.actor.mu],
            "tanh_unscale",
        )
    elif isinstance(policy, ActorCriticPolicy):
        extractor, parts = (
            policy.pi_features_extractor,
            [policy.mlp_extractor.policy_net, policy.action_net],
        )
        output = "tanh_unscale" if policy.squash_output else "clip"
    else:
        raise TypeError(f"cannot export a {type(model).__name__}: only PPO and SAC policies")
    if not isinstance(extractor, FlattenExtractor):
        raise TypeError(f"cannot export the features extractor {type(extractor).__name__}")
    modules: list[torch.nn.Module] = []
    for part in parts:
        modules.extend(part if isinstance(part, torch.nn.Sequential) else [part])
    layers = [_layer_spec(module) for module in modules]
    return layers, modules, output


def _layer_spec(module: torch.nn.Module) -> dict[str, Any]:
    if isinstance(module, torch.nn.Linear):
        return {
            "kind": "linear",
            "in_features": module.in_features,
            "out_features": module.out_features,
        }
    if isinstance(module, torch.nn.Hardtanh):
        return {"kind": "clip", "low": float(module.min_val), "high": float(module.max_val)}
    for kind, activation in ACTIVATIONS.items():
        if type(module) is activation:
            return {"kind": kind}
    raise TypeError(f"cannot export the layer {module!r}")


def _normalization(vec_normalize: VecNormalize | None) -> dict[str, Any] | None:
    if vec_normalize is None or not vec_normalize.norm_obs:
        return None
    statistics: Any = vec_normalize.obs_rms
    return {
        "mean": np.asarray(statistics.mean, dtype=np.float64).tolist(),
        "var": np.asarray(statistics.var, dtype=np.float64).tolist(),
        "epsilon": float(vec_normalize.epsilon),
        "clip": float(vec_normalize.clip_obs),
    }


def _plain(value: Any) -> Any:
    """``value`` in JSON's types (tuples become lists); anything else is an error."""
    if isinstance(value, Mapping):
        return {str(key): _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"{value!r} ({type(value).__name__}) cannot be written to a JSON config")


# --------------------------------------------------------------------------- the exported policy


class ExportedPolicy(torch.nn.Module, Policy):
    """A deterministic policy in plain torch: raw observations in, actions in the action space out.

    ``forward`` takes float64 observations ``(n, obs_dim)``; :meth:`predict` has SB3's
    interface. ``config`` is the folder's JSON config.
    """

    action_low: torch.Tensor
    action_high: torch.Tensor
    obs_mean: torch.Tensor
    obs_var: torch.Tensor

    def __init__(self, config: Mapping[str, Any], tensors: Mapping[str, torch.Tensor]):
        super().__init__()
        self.config = dict(config)
        self.name: str = config["name"]
        self.observation_shape = tuple(config["observation_space"]["shape"])
        action = config["action_space"]
        self.action_shape = tuple(action["shape"])
        modules: list[torch.nn.Module] = []
        for index, layer in enumerate(config["network"]["layers"]):
            modules.append(_layer_module(layer, index, tensors))
        self.actor = torch.nn.Sequential(*modules).eval()
        self.output = config["network"]["output"]
        if self.output not in ("clip", "tanh_unscale"):
            raise ValueError(f"unknown output stage {self.output!r} in the policy config")
        self.register_buffer("action_low", torch.tensor(action["low"], dtype=torch.float32))
        self.register_buffer("action_high", torch.tensor(action["high"], dtype=torch.float32))
        normalization = config["observation_normalization"]
        self.normalize = normalization is not None
        if normalization is not None:
            self.register_buffer(
                "obs_mean", torch.tensor(normalization["mean"], dtype=torch.float64)
            )
            self.register_buffer("obs_var", torch.tensor(normalization["var"], dtype=torch.float64))
            self.obs_epsilon = float(normalization["epsilon"])
            self.obs_clip = float(normalization["clip"])
            if (
                self.obs_mean.shape != self.observation_shape
                or self.obs_var.shape != self.observation_shape
            ):
                raise ValueError(
                    "the observation normalisation does not match the observation shape"
                )

    def forward(self, observation: torch.Tensor) -> torch.Tensor:
        observation = observation.to(torch.float64)
        if self.normalize:  # as VecNormalize: in float64, then to the policy's float32
            scaled = (observation - self.obs_mean) / torch.sqrt(self.obs_var + self.obs_epsilon)
            observation = torch.clamp(scaled, -self.obs_clip, self.obs_clip)
        action = self.actor(observation.to(torch.float32))
        if self.output == "clip":  # as SB3's predict for an unsquashed Gaussian
            return torch.clamp(action, self.action_low, self.action_high)
        squashed = torch.tanh(action)  # as SAC's mode, then SB3's unscale_action
        return self.action_low + 0.5 * (squashed + 1.0) * (self.action_high - self.action_low)

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """SB3's ``predict``: one observation or a batch in, ``(actions, state)`` out. The policy
        is deterministic only; ``deterministic=False`` is an error rather than a silent change."""
        if not deterministic:
            raise ValueError("an exported policy acts deterministically only (deterministic=True)")
        observation = np.asarray(observation, dtype=np.float64)
        single = observation.shape == self.observation_shape
        if not single and observation.shape[1:] != self.observation_shape:
            raise ValueError(
                f"observation must have shape {self.observation_shape} or (n, "
                f"{', '.join(map(str, self.observation_shape))}), not {observation.shape}"
            )
        batch = torch.as_tensor(observation.reshape(-1, *self.observation_shape))
        with torch.no_grad():
            actions = self(batch).numpy().reshape(-1, *self.action_shape)
        return (actions[0] if single else actions), state


def _layer_module(
    layer: Mapping[str, Any], index: int, tensors: Mapping[str, torch.Tensor]
) -> torch.nn.Module:
    kind = layer["kind"]
    if kind == "linear":
        module = torch.nn.Linear(int(layer["in_features"]), int(layer["out_features"]))
        weight, bias = tensors[f"actor.{index}.weight"], tensors[f"actor.{index}.bias"]
        if weight.shape != module.weight.shape or bias.shape != module.bias.shape:
            raise ValueError(f"the weights of layer {index} do not match its config")
        with torch.no_grad():
            module.weight.copy_(weight)
            module.bias.copy_(bias)
        return module
    if kind == "clip":
        return torch.nn.Hardtanh(float(layer["low"]), float(layer["high"]))
    if kind in ACTIVATIONS:
        return ACTIVATIONS[kind]()
    raise ValueError(f"unknown layer kind {kind!r} in the policy config")


# --------------------------------------------------------------------------- loading


def is_pickle_bearing(path: Path) -> bool:
    """Whether loading ``path`` would unpickle: by its suffix, or by its first bytes (a zip,
    which is how SB3 and torch save, or a pickle's protocol marker)."""
    path = Path(path)
    if path.suffix.lower() in _PICKLE_SUFFIXES:
        return True
    if path.is_file():
        with path.open("rb") as stream:
            head = stream.read(4)
        return head.startswith(b"PK\x03\x04") or head[:1] == b"\x80"
    return False


def _require_consent(path: Path, allow_pickle: bool) -> None:
    if (
        not allow_pickle
        and is_pickle_bearing(path)
        and not Path(path).resolve().is_relative_to(PACKAGE_DIR)
    ):
        raise UnsafeCheckpointError(
            f"{path} is pickle-bearing: loading it would run code it contains. Load only files "
            "you trust, with allow_pickle=True; shipped policies are safetensors + JSON folders"
        )


def load_policy(folder: Path) -> ExportedPolicy:
    """The exported policy in ``folder`` (or its ``config.json``), read without unpickling."""
    folder = Path(folder)
    if folder.is_file() and folder.name == CONFIG_FILE:
        folder = folder.parent
    if is_pickle_bearing(folder):
        raise UnsafeCheckpointError(f"{folder} is not an exported policy folder but pickle-bearing")
    config_path, weights_path = folder / CONFIG_FILE, folder / WEIGHTS_FILE
    if not (config_path.is_file() and weights_path.is_file()):
        raise FileNotFoundError(f"{folder} needs {CONFIG_FILE} and {WEIGHTS_FILE}")
    config = json.loads(config_path.read_text())
    if config.get("format") != FORMAT or config.get("format_version") != FORMAT_VERSION:
        raise ValueError(
            f"{config_path} is not a {FORMAT} config of version {FORMAT_VERSION} "
            f"(format {config.get('format')!r}, version {config.get('format_version')!r})"
        )
    return ExportedPolicy(config, load_file(str(weights_path)))


class SB3Agent(Policy):
    """An SB3 model behind frozen VecNormalize statistics, with the same ``predict`` as
    :class:`ExportedPolicy` (deterministic by default)."""

    def __init__(self, model: BaseAlgorithm, vec_normalize: VecNormalize | None = None):
        self.model, self.vec_normalize = model, vec_normalize

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        if self.vec_normalize is not None:
            observation = self.vec_normalize.normalize_obs(  # type: ignore[assignment]
                np.asarray(observation, dtype=np.float64)
            )
        return self.model.predict(observation, state, episode_start, deterministic)


def load_sb3(
    model_path: Path,
    vec_normalize_path: Path | None = None,
    *,
    allow_pickle: bool = False,
    device: str = "cpu",
) -> SB3Agent:
    """An SB3 zip (and its VecNormalize pickle) as an :class:`SB3Agent`. Both unpickle: refused
    outside the package unless ``allow_pickle=True``."""
    paths = [Path(model_path)] + ([] if vec_normalize_path is None else [Path(vec_normalize_path)])
    for path in paths:
        _require_consent(path, allow_pickle)
    with zipfile.ZipFile(model_path) as archive:
        data = json.loads(archive.read("data"))
    module = str(data.get("policy_class", {}).get("__module__", ""))
    algorithm: type[BaseAlgorithm] = WarmStartSAC if ".sac." in module else PPO
    model = algorithm.load(model_path, device=device)
    vec_normalize = None
    if vec_normalize_path is not None:
        with Path(vec_normalize_path).open("rb") as stream:
            vec_normalize = pickle.load(stream)
    return SB3Agent(model, vec_normalize)


def load_agent(path: Path, *, allow_pickle: bool = False) -> ExportedPolicy | SB3Agent:
    """Any saved agent: an exported policy folder (safe), or an SB3 zip with a
    ``vecnormalize.pkl`` beside it (pickle: refused outside the package without consent)."""
    path = Path(path)
    if path.is_dir() or path.name == CONFIG_FILE:
        return load_policy(path)
    _require_consent(path, allow_pickle)
    statistics = path.with_name("vecnormalize.pkl")
    return load_sb3(path, statistics if statistics.exists() else None, allow_pickle=allow_pickle)


# --------------------------------------------------------------------------- shipped agents


@dataclass(frozen=True)
class ShippedAgent:
    """A trained agent that ships inside the package, in the safetensors format."""

    name: str  # "residual-ppo", "residual-sac", "torque-ppo"
    env_id: str  # registered env id it was trained on
    env_kwargs: dict = field(hash=False)  # gym.make kwargs it was trained with
    path: Path  # its folder

    def load(self) -> ExportedPolicy:
        """The policy, with its observation normalisation inside; read without unpickling."""
        return load_policy(self.path)


def exported_agent(folder: Path) -> ShippedAgent | None:
    """The agent exported into ``folder`` (a shipped one, or a training run's ``policy/``), or
    None where the folder holds no exported policy's config."""
    config_path = Path(folder) / CONFIG_FILE
    if not config_path.is_file():
        return None
    config = json.loads(config_path.read_text())
    if config.get("format") != FORMAT:
        return None
    return ShippedAgent(
        name=config["name"],
        env_id=config["env_id"],
        env_kwargs=dict(config["env_kwargs"]),
        path=config_path.parent,
    )


def shipped_agents(root: Path = SHIPPED_DIR) -> list[ShippedAgent]:
    """The agents in ``root``'s ``<name>/`` folders that hold a config, sorted by name; [] if
    none."""
    found = []
    for config_path in sorted(Path(root).glob(f"*/{CONFIG_FILE}")):
        if config_path.parent.name.startswith("."):  # an export that never finished
            continue
        if (agent := exported_agent(config_path.parent)) is not None:
            found.append(agent)
    return found
