"""Score your own policy or agent on the benchmark and write its result files.

    redundant-puma-evaluate --env RedundantPuma-v1 --policy mypkg.mod:MyPolicy \\
        [--policy-kwargs '{"gain": 2.0}'] [--name mine] [--variants nominal,noise-q] [--tasks 10] \\
        [--out results]
    redundant-puma-evaluate --env RedundantPuma-v1 --agent runs/my-ppo/          # the safe format
    redundant-puma-evaluate --env RedundantPuma-v1 --agent my_model.zip --trust-pickle   # an SB3 zip

(``python -m baselines.scoring.submit`` takes the same arguments.) Each row is scored on the
benchmark's leaderboard tasks under each variant asked for and written as one result file per
variant, ``<out>/<row>.<variant>.json`` (:mod:`baselines.scoring.results`); ``python -m
baselines.scoring.benchmark evaluate --results <out>`` then puts the rows on the leaderboard
beside the shipped ones, without re-running those.

What ``--policy`` names:

* ``module:attribute`` — imported (the module must be importable: installed, or on
  ``PYTHONPATH``); a class or factory is called with ``--policy-kwargs``, an instance is used as it
  is, a plain function ``obs -> action`` is wrapped;
* the name of an installed entry point of the group ``redundant_puma.policies`` (a package declares
  ``[project.entry-points."redundant_puma.policies"] mine = "mypkg.mod:MyPolicy"``);
* a shipped row of the benchmark (``multi-criterion``, ``analytic-gradient``, …).

``--agent`` takes a folder in the safe format of :mod:`baselines.agents` (``policy.safetensors`` +
``config.json``; never unpickled), a folder of such folders named ``<algo>-seed<S>`` (one row,
its training seeds as strata), or a stable-baselines3 ``.zip``. A zip **unpickles Python objects
when it is loaded**, so it is read only with ``--trust-pickle`` (for files you made), and never
from the folders the package ships.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import json
import sys
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from ..agents import AGENTS, discover, load_policy
from ..agents import load_agent as _shipped_agent
from ..policies import Policy, SB3Policy
from .results import write_result
from .runtime import one_torch_thread
from .score import Score, as_policy, score
from .spec import BENCHMARKS, V1_BENCHMARK, BenchmarkSpec, benchmark

__all__ = ["ENTRY_POINT_GROUP", "entry_point_policies", "load_agent", "load_policy_spec", "main"]

#: The entry-point group whose entries are policies (a class, a factory, an instance or a callable).
ENTRY_POINT_GROUP = "redundant_puma.policies"


def entry_point_policies() -> dict[str, metadata.EntryPoint]:
    """The installed entry points of :data:`ENTRY_POINT_GROUP` by name (nothing is imported)."""
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def _build(obj: Any, kwargs: dict[str, Any], where: str) -> Any:
    """A class or factory called with ``kwargs``; an instance or a plain function as it is."""
    if inspect.isclass(obj):
        return obj(**kwargs)
    if kwargs and callable(obj):
        return obj(**kwargs)
    if kwargs:
        raise ValueError(f"{where}: --policy-kwargs given, but it is neither a class nor a factory")
    return obj


def load_policy_spec(
    text: str, kwargs: dict[str, Any] | None = None, spec: BenchmarkSpec = V1_BENCHMARK
) -> Any:
    """The policy (for a shipped agent row, ``{training seed: policy}``) that ``--policy text``
    names (see the module docstring); ``ValueError`` with what was tried when it names nothing."""
    kw = dict(kwargs or {})
    if ":" in text:
        mod_name, _, attr = text.partition(":")
        try:
            obj: Any = importlib.import_module(mod_name)
            for part in attr.split("."):
                obj = getattr(obj, part)
        except (ImportError, AttributeError) as e:
            raise ValueError(f"--policy {text}: cannot import it ({e})") from e
        return as_policy(_build(obj, kw, text), None)
    eps = entry_point_policies()
    if text in eps:
        return as_policy(_build(eps[text].load(), kw, text), text)
    from .v1_scoring import v1_rows

    rows = v1_rows()
    if text in rows and spec is V1_BENCHMARK:  # the shipped rows are v1's
        if kw:
            raise ValueError(f"--policy {text}: a shipped row runs at its own settings; drop --policy-kwargs")
        loaded = rows[text]()
        return loaded[0][1] if loaded[0][0] is None else dict(loaded)
    known = sorted(eps) + sorted(rows)
    raise ValueError(f"--policy {text}: neither module:attribute nor a known name; known: {', '.join(known)}")


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
    except ValueError:
        return False
    return True


def load_agent(path: str | Path, trust_pickle: bool = False, env_id: str = "RedundantPuma-v1") -> Any:
    """The policy (or ``{training seed: policy}``) of ``--agent path``; a ``.zip`` only with
    ``trust_pickle`` and never from the package's own agents folder."""
    p = Path(path)
    if p.suffix == ".zip":
        if not trust_pickle:
            raise ValueError(
                f"--agent {p}: a stable-baselines3 zip unpickles Python objects when it is loaded, which "
                "can run any code; pass --trust-pickle if you made this file, or convert it once with "
                "`python -m baselines.agents import-zip` to the safe format"
            )
        if _inside(p, AGENTS):
            raise ValueError(
                f"--agent {p}: the package's agents are read in the safe format only, never unpickled"
            )
        if not p.is_file():
            raise FileNotFoundError(f"--agent {p}: no such file")
        return _load_zip(p)
    if not p.is_dir():
        raise FileNotFoundError(f"--agent {p}: neither a .zip nor a folder")
    runs = discover(p)
    if runs:
        if len(runs) > 1:
            raise ValueError(f"--agent {p}: holds the agents of {sorted(runs)}; give one algorithm's folder")
        ((algo, seeds),) = runs.items()
        return {int(s): _shipped_agent(f, p, env_id, algo) for s, f in seeds}
    _, cfg = load_policy(p, None, env_id=env_id)
    return _shipped_agent(p, None, env_id, str(cfg.get("algo", p.name)))


def _load_zip(p: Path) -> Policy:
    """An SB3 zip (it unpickles): the algorithm read from its policy class (``<algo>.policies``;
    the shared actor-critic policy: PPO, else A2C)."""
    import zipfile

    with zipfile.ZipFile(p) as z:
        data = json.loads(z.read("data"))
    module = str(data.get("policy_class", {}).get("__module__", ""))
    parts = module.split(".")
    algos = [parts[1]] if len(parts) > 2 and parts[0] == "stable_baselines3" and parts[1] != "common" else []
    algos = algos or (["ppo", "a2c"] if module == "stable_baselines3.common.policies" else [])
    sb3 = importlib.import_module("stable_baselines3")
    errors = []
    for algo in algos:
        try:
            return SB3Policy(getattr(sb3, algo.upper()).load(p, device="cpu"), algo)
        except (AttributeError, KeyError, TypeError, ValueError) as e:
            errors.append(f"{algo}: {e}")
    raise ValueError(
        f"--agent {p}: cannot load it as an SB3 model of policy class {module!r} ({'; '.join(errors)})"
    )


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="redundant-puma-evaluate", description=__doc__.split("\n")[0])
    ap.add_argument(
        "--env", default="RedundantPuma-v1", help="the benchmark: its env id or id (default %(default)s)"
    )
    ap.add_argument(
        "--policy", action="append", default=[], metavar="SPEC", help="module:attribute or a name"
    )
    ap.add_argument("--policy-kwargs", default="{}", metavar="JSON", help="keyword arguments of the policy")
    ap.add_argument("--agent", action="append", default=[], metavar="PATH", help="agent folder or SB3 zip")
    ap.add_argument("--trust-pickle", action="store_true", help="allow --agent *.zip (it unpickles)")
    ap.add_argument("--name", default=None, help="the row's name (one policy or agent only)")
    ap.add_argument(
        "--variants", default="nominal", help="comma-separated variants, or 'all' (default nominal)"
    )
    ap.add_argument(
        "--tasks", type=int, default=None, help="only the first N leaderboard tasks (a quick look)"
    )
    ap.add_argument("--out", type=Path, default=Path("results"), help="folder of the result files")
    ap.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    ap = _parser()
    a = ap.parse_args(argv)
    try:
        spec = benchmark(a.env)
    except ValueError as e:
        ap.error(f"{e} (known: {', '.join(BENCHMARKS)})")
    try:
        kwargs = json.loads(a.policy_kwargs)
    except json.JSONDecodeError as e:
        ap.error(f"--policy-kwargs must be a JSON object: {e}")
    if not isinstance(kwargs, dict):
        ap.error("--policy-kwargs must be a JSON object")
    if not a.policy and not a.agent:
        ap.error("give at least one --policy or --agent")
    if a.name is not None and len(a.policy) + len(a.agent) > 1:
        ap.error("--name names one row: give one --policy or --agent with it")
    variants = list(spec.variants) if a.variants == "all" else [v.strip() for v in a.variants.split(",") if v]
    try:
        for v in variants:
            spec.variant(v)
        rows: list[Any] = [load_policy_spec(t, kwargs, spec) for t in a.policy]
        rows += [load_agent(t, a.trust_pickle, spec.env_id) for t in a.agent]
    except (ValueError, FileNotFoundError) as e:
        ap.error(str(e))
    one_torch_thread()
    for row in rows:
        for v in variants:
            s: Score = score(row, spec, variant=v, tasks=a.tasks, name=a.name)
            path = write_result(s, a.out)
            m = s.summary
            lo, hi = m["return_ci"]
            if not a.no_progress:
                print(
                    f"{s.row} [{v}]: return IQM {m['return_iqm']:.1f} [{lo:.1f}, {hi:.1f}], success "
                    f"{m['success']:.2f}, {m['episodes']} episodes -> {path}",
                    file=sys.stderr,
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
