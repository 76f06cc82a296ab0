"""The network an SB3 policy's settings declare, checked before anything is built.

A shipped agent's ``config.json`` names the policy's constructor settings; building the policy
from them allocates whatever they declare (``net_arch [30000, 30000]`` is about 18 GB,
``n_critics 100000`` takes a minute). So :func:`check_settings` checks every setting against a
schema (type and range, each problem a ``ValueError`` naming the key), and
:func:`expected_shapes` computes, by arithmetic alone, the ``state_dict`` shapes the settings
give for the env's observation and action sizes: SB3's MLP policies (``SACPolicy``,
``TD3Policy``, ``ActorCriticPolicy``) with the flatten extractor, no gSDE. The loader compares
them with the weights file's header (:func:`header_shapes`, read without loading a tensor) and
builds the network only when they agree, so what it allocates is what the file holds.
``tests/test_trust.py`` checks the arithmetic against policies SB3 builds.
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from typing import Any

__all__ = ["MAX_LAYERS", "MAX_WIDTH", "check_settings", "expected_shapes", "header_shapes"]

#: Bounds of the declared networks (the shipped ones are 2 × 64 and 2 × 128).
MAX_WIDTH = 4096
MAX_LAYERS = 8
MAX_CRITICS = 10
#: The second net of each algorithm's ``net_arch`` dict (the first is always ``pi``).
_SECOND = {"ppo": "vf", "sac": "qf", "td3": "qf"}
#: SB3's default ``net_arch`` of each algorithm.
_DEFAULT_ARCH = {"ppo": [64, 64], "sac": [256, 256], "td3": [400, 300]}
_BOOLS = ("normalize_images", "use_sde", "use_expln", "ortho_init", "squash_output", "full_std")
#: The settings each algorithm's policy takes (SB3 2.x constructor names, optimiser aside).
_KEYS = {
    "ppo": {"net_arch", "activation_fn", "ortho_init", "use_sde", "log_std_init", "full_std", "use_expln",
            "squash_output", "features_extractor_class", "features_extractor_kwargs",
            "share_features_extractor", "normalize_images"},
    "sac": {"net_arch", "activation_fn", "use_sde", "log_std_init", "use_expln", "clip_mean",
            "features_extractor_class", "features_extractor_kwargs", "normalize_images", "n_critics",
            "share_features_extractor"},
    "td3": {"net_arch", "activation_fn", "features_extractor_class", "features_extractor_kwargs",
            "normalize_images", "n_critics", "share_features_extractor"},
}  # fmt: skip


def _widths(v: Any, key: str) -> list[int]:
    if (
        not isinstance(v, list)
        or len(v) > MAX_LAYERS
        or any(type(w) is not int or not 1 <= w <= MAX_WIDTH for w in v)
    ):
        raise ValueError(
            f"{key} must be a list of at most {MAX_LAYERS} layer widths in [1, {MAX_WIDTH}], got {v!r}"
        )
    return list(v)


def _arch(algo: str, net_arch: Any) -> tuple[list[int], list[int]]:
    """``(pi widths, vf or qf widths)`` of a ``net_arch`` setting."""
    if net_arch is None:
        return list(_DEFAULT_ARCH[algo]), list(_DEFAULT_ARCH[algo])
    if isinstance(net_arch, dict):
        second = _SECOND[algo]
        if set(net_arch) != {"pi", second}:
            raise ValueError(
                f"net_arch must be a list or a dict with keys 'pi' and {second!r}, got {net_arch!r}"
            )
        return _widths(net_arch["pi"], "net_arch['pi']"), _widths(net_arch[second], f"net_arch[{second!r}]")
    widths = _widths(net_arch, "net_arch")
    return widths, list(widths)


def check_settings(algo: str, kwargs: dict[str, Any]) -> None:
    """``ValueError`` naming the first setting of ``kwargs`` (the policy's constructor settings,
    classes by name) that ``algo``'s policy does not take, or whose type or range is wrong."""
    unknown = sorted(set(kwargs) - _KEYS[algo])
    if unknown:
        raise ValueError(f"policy setting(s) {unknown} are not settings of the {algo} policy")
    _arch(algo, kwargs.get("net_arch"))
    for key in _BOOLS:
        if key in kwargs and kwargs[key] is not None and type(kwargs[key]) is not bool:
            raise ValueError(f"policy setting {key} must be true, false or null, got {kwargs[key]!r}")
    if kwargs.get("use_sde"):
        raise ValueError("policy setting use_sde: gSDE policies are not supported by the safe format")
    n = kwargs.get("n_critics", 2)
    if type(n) is not int or not 1 <= n <= MAX_CRITICS:
        raise ValueError(f"policy setting n_critics must be an int in [1, {MAX_CRITICS}], got {n!r}")
    for key in ("log_std_init", "clip_mean"):
        v = kwargs.get(key, 0.0)
        if type(v) not in (int, float) or not math.isfinite(v) or abs(v) > 100:
            raise ValueError(f"policy setting {key} must be a number in [-100, 100], got {v!r}")
    if kwargs.get("features_extractor_kwargs", {}) not in ({}, None):
        raise ValueError("policy setting features_extractor_kwargs must be empty (the flatten extractor)")
    share = kwargs.get("share_features_extractor", False)
    if type(share) is not bool:
        raise ValueError(f"policy setting share_features_extractor must be true or false, got {share!r}")


def _mlp(prefix: str, n_in: int, widths: list[int], n_out: int | None, start: int = 0) -> dict[str, tuple]:
    """SB3's ``create_mlp`` (Linear and activation alternating): its Linear layers' shapes."""
    out: dict[str, tuple] = {}
    prev, k = n_in, start
    for w in [*widths, *([] if n_out is None else [n_out])]:
        out[f"{prefix}.{k}.weight"], out[f"{prefix}.{k}.bias"] = (w, prev), (w,)
        prev, k = w, k + 2
    return out


def expected_shapes(algo: str, kwargs: dict[str, Any], obs_dim: int, act_dim: int) -> dict[str, tuple]:
    """The ``state_dict`` shapes of ``algo``'s SB3 MLP policy with these (checked) settings."""
    pi, second = _arch(algo, kwargs.get("net_arch"))
    last_pi = pi[-1] if pi else obs_dim
    if algo == "ppo":
        last_vf = second[-1] if second else obs_dim
        return {
            **_mlp("mlp_extractor.policy_net", obs_dim, pi, None),
            **_mlp("mlp_extractor.value_net", obs_dim, second, None),
            "action_net.weight": (act_dim, last_pi), "action_net.bias": (act_dim,),
            "log_std": (act_dim,),
            "value_net.weight": (1, last_vf), "value_net.bias": (1,),
        }  # fmt: skip
    critics: dict[str, tuple] = {}
    for k in range(kwargs.get("n_critics", 2)):
        critics.update(_mlp(f"qf{k}", obs_dim + act_dim, second, 1))
    out = {f"{net}.{key}": shape for net in ("critic", "critic_target") for key, shape in critics.items()}
    if algo == "sac":
        out.update(_mlp("actor.latent_pi", obs_dim, pi, None))
        out.update({"actor.mu.weight": (act_dim, last_pi), "actor.mu.bias": (act_dim,)})
        out.update({"actor.log_std.weight": (act_dim, last_pi), "actor.log_std.bias": (act_dim,)})
    else:
        for net in ("actor", "actor_target"):
            out.update(_mlp(f"{net}.mu", obs_dim, pi, act_dim))
    return out


def header_shapes(path: Path, file_size: int) -> dict[str, tuple]:
    """``{name: shape}`` of a safetensors file's tensors, from its header alone (no tensor is
    read); ``ValueError`` if the header is malformed, a dtype is not ``F32`` or the tensors do
    not fill the file exactly."""
    with open(path, "rb") as f:
        head = f.read(8)
        if len(head) < 8:
            raise ValueError(f"{path}: not a safetensors file (shorter than its header)")
        (n,) = struct.unpack("<Q", head)
        if n > min(file_size - 8, 16 * 1024 * 1024):
            raise ValueError(f"{path}: not a safetensors file (header length {n} beyond the file)")
        try:
            header = json.loads(f.read(n))
        except (UnicodeDecodeError, ValueError) as exc:
            raise ValueError(f"{path}: not a safetensors file (header: {exc})") from exc
    if not isinstance(header, dict):
        raise ValueError(f"{path}: not a safetensors file (header is not an object)")
    shapes: dict[str, tuple] = {}
    end = 0
    for name, entry in header.items():
        if name == "__metadata__":
            continue
        try:
            dtype, shape, (lo, hi) = entry["dtype"], tuple(entry["shape"]), entry["data_offsets"]
            ok = all(type(d) is int and d >= 0 for d in shape) and type(lo) is int and type(hi) is int
        except (KeyError, TypeError, ValueError):
            ok = False
        if not ok or dtype != "F32" or hi - lo != 4 * math.prod(shape) or lo < 0:
            raise ValueError(
                f"{path}: tensor {name!r} has a malformed entry (float32 tensors only): {entry!r}"
            )
        shapes[name] = shape
        end = max(end, hi)
    if 8 + n + end != file_size:
        raise ValueError(
            f"{path}: truncated or padded ({file_size} bytes; the header describes {8 + n + end})"
        )
    return shapes
