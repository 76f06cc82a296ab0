"""Shipped SB3 agents in a format that holds no code: weights as safetensors, settings as JSON.

A stable-baselines3 ``.zip`` unpickles Python objects when it is loaded, so a zip found in a
folder (a pull request, an unpacked archive) could run any code. A shipped agent is therefore
two plain files and a history, in ``<agents>/<algo>-seed<S>/``:

* ``policy.safetensors`` — the SB3 policy's ``state_dict`` (tensors only; the safetensors
  format has no code path);
* ``config.json`` — the algorithm, seed, env id and options, the policy's constructor settings
  (:func:`policy_settings`: JSON values, classes by whitelisted name), training provenance;
* ``history.json`` — the evaluation history of the training run (the learning curves).

:func:`load_policy` rebuilds the SB3 policy from the settings, with the observation and action
spaces of the named env, and loads the weights strictly (every tensor, every shape). It never
unpickles. The zips stay where they are made, as training artefacts under ``runs/``;
:func:`import_sb3_zip` (``python -m baselines.agents import-zip``) converts a zip *you* made (it
unpickles it, so only for your own files).

Files are untrusted input: sizes are bounded (:data:`MAX_CONFIG_BYTES`,
:data:`MAX_WEIGHTS_BYTES`), symbolic links and anything outside the agents folder are refused,
and every problem raises :class:`ValueError` (or :class:`FileNotFoundError`) naming the file.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym

from redundant_env.files import atomic_write_text

from .format import (
    _FOLDER,
    _POLICY_CLASSES,
    AGENTS,
    CONFIG_FILE,
    HISTORY_FILE,
    LEADERBOARDS,
    MAX_WEIGHTS_BYTES,
    POLICY_FILE,
    _import,
    _is_json_value,
    _settings_kwargs,
    policy_settings,
    read_json,
    save_policy,
)
from .shapes import check_settings, expected_shapes, header_shapes

__all__ = [
    "AGENTS",
    "CONFIG_FILE",
    "HISTORY_FILE",
    "LEADERBOARDS",
    "POLICY_FILE",
    "discover",
    "import_sb3_zip",
    "load_agent",
    "load_policy",
    "observation_frames",
    "policy_settings",
    "read_json",
    "save_policy",
]


def _check_folder(folder: Path, agents: Path | None) -> Path:
    """``folder`` resolved; refused if it is a link, or outside ``agents`` (when given)."""
    if folder.is_symlink():
        raise ValueError(f"{folder}: a symbolic link; refusing to follow it")
    resolved = folder.resolve()
    if agents is not None and resolved.parent != Path(agents).resolve():
        raise ValueError(f"{folder}: not a folder directly under {agents}")
    if not resolved.is_dir():
        raise FileNotFoundError(f"{folder}: no such agent folder")
    return resolved


def _read_config(folder: Path, env_id: str | None) -> dict[str, Any]:
    """The checked ``config.json`` of an agent folder: algorithm, seed, env and its options,
    the folder's name, the policy settings (``ValueError`` naming what is wrong)."""
    cfg_path = folder / CONFIG_FILE
    cfg = read_json(cfg_path)
    where = str(cfg_path)
    if not isinstance(cfg, dict):
        raise ValueError(f"{where}: not a JSON object")
    algo, seed, env = cfg.get("algo"), cfg.get("seed"), cfg.get("env_id")
    if algo not in _POLICY_CLASSES:
        raise ValueError(f"{where}: algo must be one of {sorted(_POLICY_CLASSES)}, got {algo!r}")
    if type(seed) is not int:
        raise ValueError(f"{where}: seed must be an integer, got {seed!r}")
    if not isinstance(env, str) or not env.startswith("RedundantPuma-") or env not in gym.registry:
        raise ValueError(f"{where}: env_id must be a registered RedundantPuma env, got {env!r}")
    if env_id is not None and env != env_id:
        raise ValueError(f"{folder}: an agent of {env}, not {env_id}")
    env_kwargs = cfg.get("env_kwargs", {})
    if not isinstance(env_kwargs, dict) or not _is_json_value(env_kwargs):
        raise ValueError(f"{where}: env_kwargs must be an object of plain JSON values")
    m = _FOLDER.match(folder.name)
    if m and (m["algo"], int(m["seed"])) != (algo, seed):
        raise ValueError(
            f"{folder}: the folder's name says {m['algo']} seed {int(m['seed'])}, its {CONFIG_FILE} "
            f"{algo} seed {seed}; a shipped agent's folder is <algo>-seed<S> of its config"
        )
    settings = cfg.get("policy")
    cls_name = _POLICY_CLASSES[algo][1]
    if not isinstance(settings, dict) or settings.get("class") != cls_name:
        raise ValueError(f"{where}: 'policy.class' must be {cls_name!r} for {algo}")
    try:
        check_settings(algo, settings["kwargs"])
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from exc
    return cfg


def _read_weights(
    weights: Path, algo: str, settings: dict[str, Any], dims: tuple[int, int], where: str
) -> Any:
    """The tensors of ``weights``, checked against the network ``settings`` declare for the
    observation and action sizes ``dims`` before anything is built, and for finite values."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    size = weights.stat().st_size
    if size > MAX_WEIGHTS_BYTES:
        raise ValueError(f"{weights}: larger than {MAX_WEIGHTS_BYTES} bytes")
    held = header_shapes(weights, size)
    want = expected_shapes(algo, settings["kwargs"], dims[0], dims[1])
    if held != want:
        diff = sorted(set(held) ^ set(want)) or [k for k in want if held[k] != want[k]]
        raise ValueError(
            f"{weights}: the tensors do not match the network of {where} (first differences: {diff[:3]}, "
            f"e.g. {diff[0]!r}: file {held.get(diff[0])}, settings {want.get(diff[0])})"
        )
    try:
        state = load_file(str(weights), device="cpu")
    except (SafetensorError, OSError, ValueError) as exc:
        raise ValueError(f"{weights}: not a safetensors file ({exc})") from exc
    for name, tensor in state.items():
        if not bool(tensor.isfinite().all()):
            raise ValueError(f"{weights}: tensor {name!r} holds non-finite weights (NaN or inf)")
    return state


def load_policy(
    folder: str | Path, agents: str | Path | None = AGENTS, env_id: str | None = None
) -> tuple[Any, dict[str, Any]]:
    """Rebuild a shipped SB3 policy from ``folder`` (weights + settings); never unpickles.

    ``agents``: the folder it must lie directly in (``None``: anywhere the caller names);
    ``env_id``: the env it must have been trained on (``None``: any RedundantPuma env).
    Returns ``(policy, config)``; the policy is in evaluation mode and acts with
    ``policy.predict(obs, deterministic=True)``.
    """
    folder = _check_folder(Path(folder), None if agents is None else Path(agents))
    cfg_path, weights = folder / CONFIG_FILE, folder / POLICY_FILE
    for p in (cfg_path, weights):
        if p.is_symlink():
            raise ValueError(f"{p}: a symbolic link; refusing to follow it")
        if not p.is_file():
            raise FileNotFoundError(f"{p}: missing (a shipped agent is {POLICY_FILE} + {CONFIG_FILE})")
    cfg = _read_config(folder, env_id)
    where, algo, settings = str(cfg_path), cfg["algo"], cfg["policy"]
    kwargs = _settings_kwargs(settings, where)
    try:
        env = gym.make(cfg["env_id"], **cfg.get("env_kwargs", {}))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: env_kwargs do not make {cfg['env_id']} ({exc})") from exc
    obs_space, act_space = (
        stacked_space(env.observation_space, observation_frames(cfg, where)),
        env.action_space,
    )
    env.close()
    dims = int((obs_space.shape or (0,))[0]), int((act_space.shape or (0,))[0])
    state = _read_weights(weights, algo, settings, dims, where)
    cls_module, cls_name = _POLICY_CLASSES[algo]
    try:
        policy = _import(cls_module, cls_name)(obs_space, act_space, lambda _: 0.0, **kwargs)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{where}: the policy settings do not build a {cls_name} ({exc})") from exc
    try:
        policy.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise ValueError(f"{weights}: the weights do not fit the {cls_name} of {where} ({exc})") from exc
    policy.set_training_mode(False)
    return policy, cfg


def observation_frames(cfg: dict[str, Any], where: str = CONFIG_FILE) -> int:
    """The number of stacked observations an agent reads (``config.json``'s
    ``"observation": {"frames": k}``, as ``VecFrameStack`` built them in training; absent: 1)."""
    obs = cfg.get("observation", {"frames": 1})
    frames = obs.get("frames") if isinstance(obs, dict) else None
    if (
        set(obs if isinstance(obs, dict) else ()) - {"frames"}
        or type(frames) is not int
        or not 1 <= frames <= 16
    ):
        raise ValueError(
            f"{where}: 'observation' must be {{\"frames\": k}} with an int k in [1, 16], got {obs!r}"
        )
    return frames


def stacked_space(space: Any, frames: int) -> Any:
    """``space`` as ``VecFrameStack`` stacks ``frames`` of it (the same shape; SB3's bounds)."""
    if frames == 1:
        return space
    import numpy as np

    low, high = np.repeat(space.low, frames, axis=-1), np.repeat(space.high, frames, axis=-1)
    return gym.spaces.Box(low=low, high=high, dtype=space.dtype)


def load_agent(
    folder: str | Path, agents: str | Path | None, env_id: str | None, name: str, fields: int | None = None
) -> Any:
    """A shipped agent as a leaderboard policy (:class:`baselines.policies.SB3Policy`): the
    policy of :func:`load_policy` behind the observation stack its config records."""
    from ..policies import SB3Policy

    policy, cfg = load_policy(folder, agents, env_id)
    return SB3Policy(policy, name, fields=fields, frames=observation_frames(cfg))


def discover(agents: str | Path = AGENTS) -> dict[str, list[tuple[str, Path]]]:
    """``{algo: [(seed, folder), ...]}`` of the agent folders in ``agents``, found by name
    (``<algo>-seed<S>``) and nothing else: no file is opened. Sorted by seed."""
    out: dict[str, list[tuple[str, Path]]] = {}
    root = Path(agents)
    if not root.is_dir():
        return out
    for d in sorted(root.iterdir()):
        m = _FOLDER.match(d.name)
        if m and (d.is_dir() or d.is_symlink()):
            out.setdefault(m["algo"], []).append((str(int(m["seed"])), d))
    for runs in out.values():
        runs.sort(key=lambda sf: int(sf[0]))
    return out


def _env_of(obs_shape: tuple[int, ...], env_id: str | None, where: str) -> str:
    """The RedundantPuma env whose observation has ``obs_shape`` (``env_id``, if given, must
    be it); ``ValueError`` if none or several."""
    ids = sorted(k for k in gym.registry if k.startswith("RedundantPuma-"))
    fits = []
    for k in ids:
        env = gym.make(k)
        if env.observation_space.shape == tuple(obs_shape):
            fits.append(k)
        env.close()
    if env_id is not None:
        if env_id not in ids:
            raise ValueError(f"env_id must be one of {ids}, got {env_id!r}")
        if env_id not in fits:
            raise ValueError(
                f"{where}: its observations have shape {tuple(obs_shape)}, not those of {env_id}"
            )
        return env_id
    if len(fits) != 1:
        raise ValueError(
            f"{where}: observations of shape {tuple(obs_shape)} fit {fits or 'no env'}; give --env"
        )
    return fits[0]


def import_sb3_zip(
    zip_path: str | Path,
    dest: str | Path = AGENTS,
    algo: str | None = None,
    seed: int | None = None,
    env_id: str | None = None,
) -> Path:
    """Convert an SB3 ``.zip`` into a shipped agent folder ``dest/<algo>-seed<S>/``.

    **Unpickles the zip**: only for files you made or trust. A ``config.json`` beside the zip
    (as :mod:`baselines.training.train` writes) supplies ``algo``, ``seed``, ``env_id`` and the
    provenance, and a ``history.json`` beside it is copied. The env is ``env_id`` (checked
    against the model's observation space), the config's, or the one whose observation space
    the model's has (v0: 21 features, v1: 24).
    """
    zip_path = Path(zip_path)
    side = zip_path.parent / CONFIG_FILE
    cfg: dict[str, Any] = read_json(side) if side.is_file() else {}
    algo = algo or cfg.get("algo")
    seed = cfg.get("seed") if seed is None else seed
    if algo not in _POLICY_CLASSES or type(seed) is not int:
        raise ValueError(
            f"give algo (one of {sorted(_POLICY_CLASSES)}) and an int seed, got {algo!r}, {seed!r}"
        )
    model = _import("stable_baselines3", algo.upper()).load(zip_path, device="cpu")
    env_id = _env_of(model.observation_space.shape, env_id or cfg.get("env_id"), str(zip_path))
    out = Path(dest) / f"{algo}-seed{seed}"
    out.mkdir(parents=True, exist_ok=True)
    cfg = {**cfg, "algo": algo, "seed": seed, "env_id": env_id}
    cfg.setdefault("env_kwargs", {})
    cfg["policy"] = policy_settings(model.policy)
    cfg["imported_from"] = f"{zip_path.name}, by `python -m baselines.agents import-zip`"
    save_policy(model.policy, out / POLICY_FILE)
    atomic_write_text(out / CONFIG_FILE, json.dumps(cfg, indent=1) + "\n")
    hist = zip_path.parent / HISTORY_FILE
    if hist.is_file() and hist.resolve() != (out / HISTORY_FILE).resolve():
        atomic_write_text(out / HISTORY_FILE, hist.read_text(encoding="utf-8"))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m baselines.agents", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    imp = sub.add_parser("import-zip", help="convert an SB3 zip you made into a shipped agent (unpickles it)")
    imp.add_argument("zip", type=Path)
    imp.add_argument("--out", type=Path, default=AGENTS, help="agents folder (default: leaderboards/agents)")
    imp.add_argument("--algo", choices=sorted(_POLICY_CLASSES), default=None)
    imp.add_argument("--seed", type=int, default=None)
    imp.add_argument(
        "--env",
        default=None,
        help="the env id (default: the config.json beside the zip, else the env whose observation space "
        "the model's has)",
    )
    chk = sub.add_parser("check", help="load every shipped agent in a folder (no unpickling)")
    chk.add_argument("--agents", type=Path, default=AGENTS)
    args = ap.parse_args(argv)
    if args.cmd == "import-zip":
        print(f"written: {import_sb3_zip(args.zip, args.out, args.algo, args.seed, args.env)}")
        return 0
    bad = 0
    for algo, runs in discover(args.agents).items():
        for seed, folder in runs:
            try:
                load_policy(folder, args.agents)
                print(f"ok      {algo} seed {seed}: {folder}")
            except (ValueError, OSError) as exc:
                bad += 1
                print(f"failed  {algo} seed {seed}: {exc}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
