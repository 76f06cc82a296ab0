"""The documentation site's build (``docs/conf.py``): a cross-reference that does not resolve
fails it, and the pages it renders exist. CI builds the whole site with ``-W -n`` (``.ci/run``);
these build a one-page project with the same configuration."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"

pytest.importorskip("sphinx")
pytest.importorskip("myst_parser")

_PAGE = """# A page

```{{eval-rst}}
.. py:function:: redundant_env.envs.spec.spec(version)

.. py:class:: redundant_env.envs.spec.EnvSpec
```

The version's spec: {{func}}`{target}`, and a short name that the site's resolver finds:
{{class}}`EnvSpec`.
"""


def _build(tmp_path: Path, target: str) -> subprocess.CompletedProcess[str]:
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(DOCS / "conf.py", src / "conf.py")
    (src / "index.md").write_text(_PAGE.format(target=target))
    cmd = [sys.executable, "-m", "sphinx", "-W", "-n", "-q", "-b", "html", str(src), str(tmp_path / "out")]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_a_good_cross_reference_builds(tmp_path):
    done = _build(tmp_path, "redundant_env.envs.spec.spec")
    assert done.returncode == 0, done.stderr
    html = (tmp_path / "out" / "index.html").read_text()
    assert (
        'href="#redundant_env.envs.spec.spec"' in html and 'href="#redundant_env.envs.spec.EnvSpec"' in html
    )


def test_a_broken_cross_reference_fails_the_build(tmp_path):
    done = _build(tmp_path, "redundant_env.envs.spec.no_such_function")
    assert done.returncode != 0
    assert "redundant_env.envs.spec.no_such_function" in done.stderr


def test_a_broken_link_between_pages_fails_the_build(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(DOCS / "conf.py", src / "conf.py")
    (src / "index.md").write_text("# A page\n\nSee [the other page](no-such-page.md).\n")
    cmd = [sys.executable, "-m", "sphinx", "-W", "-n", "-q", "-b", "html", str(src), str(tmp_path / "out")]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode != 0 and "no-such-page" in done.stderr


def test_every_page_is_in_the_table_of_contents():
    """Each Markdown page under ``docs/`` is reachable from the front page's or a section's toctree."""
    pages = {p.relative_to(DOCS).with_suffix("").as_posix() for p in DOCS.rglob("*.md")}
    listed = set()
    for p in DOCS.rglob("*.md"):
        for block in re.findall(r"```\{toctree\}\n(.*?)```", p.read_text(), flags=re.S):
            base = p.parent.relative_to(DOCS)
            for line in block.splitlines():
                if line.strip() and not line.startswith(":"):
                    listed.add((base / line.strip()).as_posix())
    assert pages - {"index"} <= listed, sorted(pages - {"index"} - listed)


#: phrasing that ties a figure to one machine or one moment; such figures belong on the
#: Performance page, which names the machine and the date
_MACHINE_BOUND = re.compile(r"this machine|2-core|half speed|half its usual|on the idle|\btoday\b", re.I)


def test_machine_bound_figures_live_on_the_performance_page():
    pages = [ROOT / "README.md", *(p for p in DOCS.rglob("*.md") if p.name != "performance.md")]
    found = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()[:80]}"
        for p in pages
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if _MACHINE_BOUND.search(line)
    ]
    assert not found, found
    assert "December 2026" in (DOCS / "performance.md").read_text()


def test_the_readme_is_short():
    """A newcomer's page: at most about 150 lines, the rest on the site."""
    assert len((ROOT / "README.md").read_text().splitlines()) <= 150
