"""The shipped-agent format's pieces: where agents live, the file names and size bounds, the
policy classes and the class-valued settings allowed, and the JSON side (:func:`policy_settings`,
:func:`save_policy`, :func:`read_json`). :mod:`baselines.agents` loads and converts agents with
them."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

from redundant_env.files import atomic_path
from redundant_env.files import read_json as _read_json

__all__ = [
    "AGENTS",
    "CONFIG_FILE",
    "HISTORY_FILE",
    "LEADERBOARDS",
    "MAX_CONFIG_BYTES",
    "MAX_WEIGHTS_BYTES",
    "POLICY_FILE",
    "policy_settings",
    "read_json",
    "save_policy",
]


def _leaderboards() -> Path:
    here = Path(__file__).resolve().parents[1]  # the baselines package
    repo = here.parent
    if (repo / "pyproject.toml").is_file() and (repo / "leaderboards").is_dir():
        return repo / "leaderboards"  # a checkout (or an editable install of one)
    return here / "leaderboards"  # a wheel install: the copy shipped as package data


#: The committed leaderboards and shipped agents: the repository's ``leaderboards/`` in a
#: checkout, the copy shipped inside the wheel (``baselines/leaderboards``) in an install.
LEADERBOARDS = _leaderboards()
#: Where the evaluator finds shipped agents by default.
AGENTS = LEADERBOARDS / "agents"
POLICY_FILE = "policy.safetensors"
CONFIG_FILE = "config.json"
HISTORY_FILE = "history.json"
#: Bounds on what :func:`load_policy` reads (the shipped files are about 1 kB and 150 kB).
MAX_CONFIG_BYTES = 1024 * 1024
MAX_WEIGHTS_BYTES = 256 * 1024 * 1024

_FOLDER = re.compile(r"^(?P<algo>[a-z][a-z0-9]*)-seed(?P<seed>[0-9]{1,9})$")

#: Policy class of each algorithm (SB3's ``MlpPolicy``).
_POLICY_CLASSES = {
    "sac": ("stable_baselines3.sac.policies", "SACPolicy"),
    "td3": ("stable_baselines3.td3.policies", "TD3Policy"),
    "ppo": ("stable_baselines3.common.policies", "ActorCriticPolicy"),
}
#: Constructor settings that hold classes: the classes allowed, by name.
_CLASS_SETTINGS = {
    "activation_fn": ("torch.nn", ("ReLU", "Tanh", "ELU", "LeakyReLU", "GELU", "SiLU", "Sigmoid")),
    "features_extractor_class": ("stable_baselines3.common.torch_layers", ("FlattenExtractor",)),
}
#: Constructor settings that do not shape the network (the optimiser is not shipped).
_DROPPED = ("observation_space", "action_space", "lr_schedule", "optimizer_class", "optimizer_kwargs")


def _import(module: str, name: str) -> Any:
    import importlib

    return getattr(importlib.import_module(module), name)


def _is_json_value(v: Any, depth: int = 0) -> bool:
    """A JSON scalar, or a short list / string-keyed dict of them (nesting at most 4)."""
    if v is None or type(v) in (bool, int, str):
        return True
    if type(v) is float:
        return math.isfinite(v)
    if depth >= 4:
        return False
    if isinstance(v, list):
        return len(v) <= 64 and all(_is_json_value(x, depth + 1) for x in v)
    if isinstance(v, dict):
        return len(v) <= 64 and all(type(k) is str and _is_json_value(x, depth + 1) for k, x in v.items())
    return False


def policy_settings(policy: Any) -> dict[str, Any]:
    """The constructor settings of an SB3 policy as JSON: ``{"class": ..., "kwargs": {...}}``.

    Spaces and the optimiser are left out (the spaces come from the env at load time; the
    optimiser is not needed to act); classes are stored by their whitelisted names.
    """
    kwargs: dict[str, Any] = {}
    for key, value in policy._get_constructor_parameters().items():
        if key in _DROPPED:
            continue
        if key in _CLASS_SETTINGS:
            allowed = _CLASS_SETTINGS[key][1]
            if getattr(value, "__name__", None) not in allowed:
                raise ValueError(f"policy setting {key}={value!r} is not one of {allowed}")
            kwargs[key] = value.__name__
        elif _is_json_value(value):
            kwargs[key] = value
        else:
            raise ValueError(f"policy setting {key}={value!r} cannot be stored as JSON")
    return {"class": type(policy).__name__, "kwargs": kwargs}


def save_policy(policy: Any, path: str | Path) -> Path:
    """Write the policy's weights to ``path`` (safetensors, atomically)."""
    from safetensors.torch import save_file

    tensors = {k: v.detach().cpu().contiguous().clone() for k, v in policy.state_dict().items()}
    path = Path(path)
    with atomic_path(path) as tmp:
        save_file(tensors, str(tmp), metadata={"format": "redundant-puma/sb3-policy/v1"})
    return path


def read_json(path: str | Path, max_bytes: int = MAX_CONFIG_BYTES) -> Any:
    """Parse an agent's JSON file (bounded, finite numbers); ``ValueError`` naming the file if it
    is not one, or if it is a symbolic link."""
    path = Path(path)
    if path.is_symlink():
        raise ValueError(f"{path}: a symbolic link; refusing to follow it")
    return _read_json(path, max_bytes)


def _settings_kwargs(policy: Any, where: str) -> dict[str, Any]:
    if not isinstance(policy, dict) or type(policy.get("kwargs")) is not dict:
        raise ValueError(f"{where}: 'policy' must be an object with 'class' and 'kwargs'")
    out: dict[str, Any] = {}
    for key, value in policy["kwargs"].items():
        if key in _CLASS_SETTINGS:
            module, allowed = _CLASS_SETTINGS[key]
            if value not in allowed:
                raise ValueError(f"{where}: policy setting {key}={value!r} is not one of {allowed}")
            out[key] = _import(module, value)
        elif key in _DROPPED or not _is_json_value(value):
            raise ValueError(f"{where}: policy setting {key!r} is not allowed or not plain JSON")
        else:
            out[key] = value
    return out
