"""Counts of the code's shape in the packages (``redundant_env``, ``baselines``, ``anfis``) and
the benchmark scripts (``benchmarks``):
what ``tests/test_structure.py`` holds at zero, printed by ``python tests/structure.py [ROOT]``
(``ROOT``: a checkout, default this one) so that two commits can be compared.

- ``law_checks``: comparisons with a tracking law's name (``== "pid"``, ``controller != …``)
  outside the law registry (``redundant_env/control/laws.py``);
- ``version_checks``: comparisons with an env version or id (``version == 1``,
  ``env_id == V1_ID``, ``env_id.endswith("v1")``) outside the env specs
  (``redundant_env/envs/spec.py``);
- ``core_reach_ins``: ``x._core`` where ``x`` is not ``self``;
- ``long_modules``: modules over :data:`MAX_MODULE_LINES` lines, the compiled kernel aside;
- ``long_functions``: functions over :data:`MAX_FUNCTION_LINES` lines, the compiled kernel's
  aside (its loops are written out for numba).
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

PACKAGES = ("redundant_env", "baselines", "anfis", "benchmarks")
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60
#: the compiled kernels: loops written out for numba (exempt from both length limits)
KERNELS = ("redundant_env/engine/_compiled.py", "redundant_env/engine/_adaptive.py")
LAW_REGISTRY = "redundant_env/control/laws.py"
ENV_SPECS = "redundant_env/envs/spec.py"

_LAW = r"""["'](?:pinv|dls|pid|adaptive)["']"""
LAW_CHECK = re.compile(
    rf"(?:==|!=)\s*{_LAW}|{_LAW}\s*(?:==|!=)"
    r"|\bcontroller\s*(?:==|!=|in\b|not in\b)|(?<!laws)\.get\(\w*\.?controller\)"
)
VERSION_CHECK = re.compile(
    r"\b(?:version|VERSION)\s*(?:==|!=|in\b|not in\b|>|<)|(?:==|!=)\s*\w*\.?(?:version|VERSION)\b"
    r"|(?:==|!=)\s*(?:V\d_ID|ENV_ID)\b|\b(?:V\d_ID|ENV_ID)\s*(?:==|!=)"  # an env id compared
    r"|(?:==|!=)\s*[\"']RedundantPuma-v\d|[\"']RedundantPuma-v\d[\"']\s*(?:==|!=)|\.endswith\([\"']v\d"
)
CORE_REACH = re.compile(r"(?<!self)\._core\b")


def modules(root: Path) -> list[Path]:
    """The packages' Python files under ``root``, sorted."""
    return sorted(p for pkg in PACKAGES for p in (root / pkg).rglob("*.py") if "__pycache__" not in p.parts)


def _code_lines(text: str) -> list[str]:
    """The lines of ``text`` with comments removed (strings kept: a docstring is no comparison
    only if it holds none, and none of ours does)."""
    return [line.split("#", 1)[0] for line in text.splitlines()]


def counts(root: Path) -> dict[str, list[str]]:
    """Every finding under ``root`` by kind, as ``path:line`` (or ``path (n lines)``) strings."""
    found: dict[str, list[str]] = {k: [] for k in ("law_checks", "version_checks", "core_reach_ins")}
    found["long_modules"], found["long_functions"] = [], []
    for path in modules(root):
        rel = path.relative_to(root).as_posix()
        text = path.read_text()
        for i, line in enumerate(_code_lines(text), 1):
            if rel != LAW_REGISTRY and LAW_CHECK.search(line):
                found["law_checks"].append(f"{rel}:{i}")
            if rel != ENV_SPECS and VERSION_CHECK.search(line):
                found["version_checks"].append(f"{rel}:{i}")
            if CORE_REACH.search(line):
                found["core_reach_ins"].append(f"{rel}:{i}")
        if rel in KERNELS:
            continue
        n = len(text.splitlines())
        if n > MAX_MODULE_LINES:
            found["long_modules"].append(f"{rel} ({n} lines)")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                length = (node.end_lineno or node.lineno) - node.lineno + 1
                if length > MAX_FUNCTION_LINES:
                    found["long_functions"].append(f"{rel}:{node.lineno} {node.name} ({length} lines)")
    return found


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    root = Path(args[0]) if args else Path(__file__).resolve().parents[1]
    for kind, items in counts(root).items():
        print(f"{kind}: {len(items)}")
        for item in items:
            print(f"    {item}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
