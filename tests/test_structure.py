"""The code's shape (``tests/structure.py``): no comparison with a tracking law's name outside
the law registry, none with an env version outside the specs, no ``_core`` reach-in, no module
over 400 lines and no function over 60 (the numba kernels aside) — and each count catches its
finding."""

from __future__ import annotations

from pathlib import Path

import structure  # tests/structure.py

ROOT = Path(__file__).resolve().parents[1]


def test_the_packages_hold_every_count_at_zero():
    found = structure.counts(ROOT)
    assert found == {k: [] for k in found}, found


def test_each_count_catches_its_finding(tmp_path):
    pkg = tmp_path / "redundant_env"
    pkg.mkdir()
    body = "\n".join(f"    x{i} = {i}" for i in range(61))
    (pkg / "bad.py").write_text(
        'def f(cfg, env):\n    if cfg.controller == "pid":\n        pass\n'
        "    if cfg.version == 1:\n        pass\n    if env_id == V1_ID:\n        pass\n"
        "    return env.unwrapped._core\n\n\ndef g():\n" + body + "\n" + "\n" * 340
    )
    found = structure.counts(tmp_path)
    assert [len(found[k]) for k in ("law_checks", "version_checks", "core_reach_ins")] == [1, 2, 1]
    assert found["long_modules"] == ["redundant_env/bad.py (412 lines)"]
    assert found["long_functions"] == ["redundant_env/bad.py:11 g (62 lines)"]
