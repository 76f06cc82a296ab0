"""Copy the generated leaderboard tables into the README and the documentation's pages:
``python -m baselines.scoring.readme_tables``.

The README and each page under ``docs/`` (:func:`pages`) embed each table between
``<!-- table:FILE -->`` and ``<!-- /table -->`` markers, ``FILE`` being a Markdown file under
``leaderboards/`` (``FILE#Section``: its section ``## Section``; ``FILE#Section rows=N``: the
table's first N rows); this command replaces what stands between the markers with the first
table of that file or section, so that a page shows exactly what the evaluator wrote. Two more
generated blocks reproduce the paper's tables: ``paper-table1.md`` (the ANFIS nets, from the
metadata that ``python -m anfis.train`` stores in ``anfis/models/*.json``) and
``paper-table2.md`` (analytic vs ANFIS, from ``leaderboards/RedundantPuma-v0.json``);
``env-docstring`` is the env's docstring (its spec: description, spaces, rewards, episode end,
arguments — generated from the validation —, rendering and version history), the one source of
the env's page (``env-v1-docstring``, ``env-v2-docstring``: v1's and v2's).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from redundant_env.files import atomic_write_text, read_consistent

_BLOCK = re.compile(
    r"(<!-- table:(?P<file>[\w.\-/]+)(?:#(?P<section>[^>]*?))?(?: rows=(?P<rows>\d+))? -->\n)"
    r"(?P<body>.*?)(?P<end><!-- /table -->)",
    re.S,
)


PAPER_TABLE1 = {
    "net1": (400, "Π-sig", 7, 400, 1.29),
    "net2": (400, "bell", 3, 700, 2.21),
    "net3": (400, "bell", 9, 400, 3.78),
}
PAPER_TABLE2 = {
    "analytic-gradient": (43.9138, 5.8775, 0.4900, 0.5661, 0.5172),
    "anfis": (43.0217, 6.5886, 0.4596, 0.0866, 0.1174),
}


def paper_table1(models: Path) -> str:
    rows = [
        "| net | N | shape (ours) | sets | epochs | training RMSE (rad/s) | training SSE (rad²/s²) "
        "| checking RMSE (rad/s) | paper: shape, e_Q |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, (_n, shape, _sets, _ep, eq) in PAPER_TABLE1.items():
        d = json.loads((models / f"{name}.json").read_text(encoding="utf-8"))
        m = d["meta"]
        rows.append(
            f"| {name} | {m['n_pairs']} | {d['mf_type']} | {d['mfs_per_input'][0]} | {m['epochs']} | "
            f"{m['train_rmse']:.4f} | {m['train_rmse'] ** 2 * m['n_pairs']:.2f} | "
            f"{m['check_rmse']:.4f} | {shape}, {eq} |"
        )
    return "\n".join(rows)


def paper_table2(leaderboard_json: Path) -> str:
    res = json.loads(read_consistent(leaderboard_json))["policies"]
    rows = ["| method | τ1 (N·m) | τ2 (N·m) | τ3 (N·m) | e_x | e_z |", "|---|---|---|---|---|---|"]
    for name, paper in PAPER_TABLE2.items():
        a = res[name]["aggregate"]
        ours = [
            a["mean_abs_tau_1"][0],
            a["mean_abs_tau_2"][0],
            a["mean_abs_tau_3"][0],
            a["mean_abs_ex_mm"][0],
            a["mean_abs_ez_mm"][0],
        ]
        rows.append(
            f"| {name} (here) | {ours[0]:.2f} | {ours[1]:.2f} | {ours[2]:.3f} | {ours[3]:.4f} mm | "
            f"{ours[4]:.4f} mm |"
        )
        rows.append(
            f"| {name} (paper) | {paper[0]} | {paper[1]} | {paper[2]} | {paper[3]} (unit not given) | "
            f"{paper[4]} |"
        )
    return "\n".join(rows)


def env_docs(version: int = 0) -> str:
    """The env's docstring from its first section on (the spec, as Gymnasium's envs keep it; its
    sections are level-2 headings under the env page's title)."""
    from redundant_env.envs.spec import spec

    doc = spec(version).env_class().__doc__ or ""
    return doc[doc.index("## Description") :].rstrip()


def pages(root: Path) -> list[Path]:
    """The files that embed generated blocks: the README and every page under ``docs/``."""
    return [root / "README.md", *sorted((root / "docs").rglob("*.md"))]


def update(readme: Path, leaderboards: Path) -> int:
    """Rewrite the marked tables of ``readme`` (a Markdown file); returns how many were replaced."""
    text = readme.read_text(encoding="utf-8")
    count = 0

    def repl(m: re.Match) -> str:
        nonlocal count
        if m.group("file") == "paper-table1.md":
            count += 1
            return f"{m.group(1)}{paper_table1(leaderboards.parent / 'anfis' / 'models')}\n{m.group('end')}"
        if m.group("file") == "paper-table2.md":
            count += 1
            return f"{m.group(1)}{paper_table2(leaderboards / 'RedundantPuma-v0.json')}\n{m.group('end')}"
        docs = {"env-docstring": 0, "env-v1-docstring": 1, "env-v2-docstring": 2}
        if m.group("file") in docs:
            count += 1
            return f"{m.group(1)}{env_docs(docs[m.group('file')])}\n{m.group('end')}"
        source = read_consistent(leaderboards / m.group("file"))
        if m.group("section"):  # the table under the heading "## <section>"
            head = source.find(f"## {m.group('section')}")
            if head < 0:
                raise ValueError(f"no section {m.group('section')!r} in {m.group('file')}")
            source = source[head:]
        first = re.search(r"^\|", source, flags=re.M)  # the first table (of the section)
        if first is None:
            raise ValueError(f"no table in {m.group('file')}")
        i = first.start()
        count += 1
        table = source[i:].split("\n\n")[0].strip()
        if m.group("rows"):  # the header, its rule and the first N rows
            table = "\n".join(table.split("\n")[: 2 + int(m.group("rows"))])
        return f"{m.group(1)}{table}\n{m.group('end')}"

    new = _BLOCK.sub(repl, text)
    if new != text:
        atomic_write_text(readme, new)
    return count


def update_all(root: Path) -> dict[str, int]:
    """Rewrite the marked tables of every page under ``root`` (:func:`pages`); the count per page
    that has any."""
    counts = {str(p.relative_to(root)): update(p, root / "leaderboards") for p in pages(root)}
    return {k: n for k, n in counts.items() if n}


def main() -> int:
    counts = update_all(Path("."))
    for page, n in counts.items():
        print(f"{page}: {n} tables updated")
    print(f"{sum(counts.values())} tables in {len(counts)} files")
    return 0


if __name__ == "__main__":
    sys.exit(main())
