"""ANFIS: membership functions, initialisation, least squares, hybrid learning, files, policy."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from anfis.membership import GaussMF, GBellMF, PiMF, PSigMF, make_mf
from anfis.model import ANFIS
from anfis.train import PAPER_NETS, fit_consequents, hybrid_train
from redundant_env.layout import OBS

X = torch.linspace(-0.3, 1.3, 41, dtype=torch.float64)


def _closed(kind, p, x):
    if kind == "gbellmf":
        a, b, c = p
        return 1 / (1 + np.abs((x - c) / a) ** (2 * b))
    if kind == "gaussmf":
        s, c = p
        return np.exp(-((x - c) ** 2) / (2 * s**2))
    if kind == "psigmf":
        a1, c1, a2, c2 = p
        return 1 / (1 + np.exp(-a1 * (x - c1))) / (1 + np.exp(-a2 * (x - c2)))
    a, b, c, d = p  # pimf, MATLAB's piecewise definition

    def smf(x, a, b):
        return np.where(
            x <= a,
            0,
            np.where(
                x <= (a + b) / 2,
                2 * ((x - a) / (b - a)) ** 2,
                np.where(x <= b, 1 - 2 * ((x - b) / (b - a)) ** 2, 1),
            ),
        )

    return smf(x, a, b) * (1 - smf(x, c, d))


PARAMS = {
    "gbellmf": [0.2, 1.7, 0.4],
    "gaussmf": [0.15, 0.6],
    "psigmf": [9.0, 0.2, -7.0, 0.8],
    "pimf": [0.1, 0.35, 0.5, 0.9],
}
CLS = {"gbellmf": GBellMF, "gaussmf": GaussMF, "psigmf": PSigMF, "pimf": PiMF}


@pytest.mark.parametrize("kind", sorted(PARAMS))
def test_membership_equals_closed_form(kind):
    mf = CLS[kind](torch.tensor([PARAMS[kind]], dtype=torch.float64))
    np.testing.assert_allclose(
        mf(X)[:, 0].detach().numpy(), _closed(kind, PARAMS[kind], X.numpy()), atol=1e-14
    )


@pytest.mark.parametrize("kind", sorted(PARAMS))
def test_membership_gradients_equal_finite_differences(kind):
    """Autograd's gradients wrt the parameters and the input against central differences."""
    x = torch.tensor([0.05, 0.3, 0.47, 0.66, 0.83], dtype=torch.float64)  # off pimf's knots
    p0 = torch.tensor([PARAMS[kind]], dtype=torch.float64)
    mf = CLS[kind](p0)

    def f(p, xx):
        return torch.func.functional_call(mf, {"params": p}, (xx,))

    assert torch.autograd.gradcheck(f, (p0.clone().requires_grad_(), x.clone().requires_grad_()))


@pytest.mark.parametrize("kind", ["gbellmf", "gaussmf"])
def test_grid_initialisation_crosses_at_one_half(kind):
    mf = make_mf(kind, 5, 0.0, 1.0)
    centres = mf.params[:, -1].detach().numpy()
    np.testing.assert_allclose(centres, np.linspace(0, 1, 5))
    mid = torch.tensor((centres[:-1] + centres[1:]) / 2, dtype=torch.float64)
    mu = mf(mid).detach().numpy()
    for k in range(4):
        assert mu[k, k] == pytest.approx(0.5) and mu[k, k + 1] == pytest.approx(0.5)


@pytest.mark.parametrize("kind", ["psigmf", "pimf"])
def test_grid_initialisation_of_the_pi_shapes(kind):
    mf = make_mf(kind, 7)
    c = np.linspace(0, 1, 7)
    mu = mf(torch.tensor(c, dtype=torch.float64)).detach().numpy()
    assert np.all(np.argmax(mu, axis=1) == np.arange(7))  # each set peaks at its centre
    mid = torch.tensor((c[:-1] + c[1:]) / 2, dtype=torch.float64)
    m = mf(mid).detach().numpy()
    for k in range(6):
        assert m[k, k] == pytest.approx(0.5, abs=0.02) and m[k, k + 1] == pytest.approx(0.5, abs=0.02)


def test_least_squares_recovers_known_consequents_exactly():
    rng = np.random.default_rng(0)
    net = ANFIS(2, [3, 2], "gaussmf", [(-1.0, 1.0), (0.0, 2.0)])
    truth = torch.tensor(rng.normal(size=net.consequents.shape))
    with torch.no_grad():
        net.consequents.copy_(truth)
    x = np.stack([rng.uniform(-1, 1, 300), rng.uniform(0, 2, 300)], axis=1)
    y = net.predict(x)
    with torch.no_grad():
        net.consequents.zero_()
    assert fit_consequents(net, x, y) < 1e-12
    np.testing.assert_allclose(net.consequents.detach().numpy(), truth.numpy(), atol=1e-8)


def test_hybrid_training_fits_a_smooth_function():
    """Target sin(2πx) + x on [0, 1] with 5 bell sets: held-out RMSE below 0.01 (measured 0.002),
    well below the 0.04 of the initial least-squares fit alone."""
    rng = np.random.default_rng(1)
    x, xc = rng.uniform(0, 1, 200), np.linspace(0.01, 0.99, 97)

    def f(v):
        return np.sin(2 * np.pi * v) + v

    net = ANFIS(1, 5, "gbellmf")
    before = fit_consequents(net, x, f(x))
    res = hybrid_train(net, x, f(x), 150)
    rmse = float(np.sqrt(np.mean((net.predict(xc) - f(xc)) ** 2)))
    assert rmse < 0.01 < before
    assert len(res.history) == 150 and res.history[-1]["step"] != 0.01  # the step size adapted


def test_checking_data_keeps_the_best_epoch():
    rng = np.random.default_rng(2)
    x = rng.uniform(0, 1, 30)
    y = np.sin(6 * x) + rng.normal(0, 0.3, 30)  # noisy: later epochs overfit
    xc = rng.uniform(0, 1, 30)
    net = ANFIS(1, 9, "gbellmf")
    res = hybrid_train(net, x, y, 60, step=0.05, x_check=xc, y_check=np.sin(6 * xc))
    best = min(h["check_rmse"] for h in res.history)
    assert res.history[res.best_epoch]["check_rmse"] == best
    assert float(np.sqrt(np.mean((net.predict(xc) - np.sin(6 * xc)) ** 2))) == pytest.approx(best, rel=1e-9)


def test_save_load_round_trip_and_tampering(tmp_path):
    net = ANFIS(1, 4, "psigmf", [(0.0, 0.2)])
    hybrid_train(net, np.linspace(0, 0.2, 50), np.linspace(0, 1, 50) ** 2, 5)
    p = tmp_path / "net.json"
    net.save(p, extra={"note": "test"})
    back = ANFIS.load(p)
    x = np.linspace(0, 0.2, 13)
    np.testing.assert_array_equal(back.predict(x), net.predict(x))
    d = json.loads(p.read_text())
    for mutate, match in [
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d["consequents"].pop(), "consequents"),
        (lambda d: d["premises"][0][0].append(1.0), "premises"),
        (lambda d: d["premises"][0][0].__setitem__(0, math.inf), "finite"),
        (lambda d: d.pop("mf_type"), "corrupt"),
        (lambda d: d.update(mf_type="trimf"), "mf_type"),
    ]:
        bad = json.loads(json.dumps(d))
        mutate(bad)
        q = tmp_path / "bad.json"
        q.write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=match):
            ANFIS.load(q)
    q.write_text("{not json")
    with pytest.raises(ValueError, match="JSON"):
        ANFIS.load(q)


def _hostile_files(good: dict) -> dict[str, str]:
    """Texts an attacker (or a bad disk) might put where a net file belongs."""
    fmt = good["format"]

    def with_(**kw):
        return json.dumps({**good, **kw})

    depth = 200_000
    return {
        "deep nesting": with_(consequents="@").replace('"@"', "[" * depth + "]" * depth),
        "n_inputs 1e400": with_(n_inputs="@").replace('"@"', "1e400"),
        "n_inputs huge int": with_(n_inputs="@").replace('"@"', "9" * 400),
        "n_inputs string": with_(n_inputs="1"),
        "n_inputs float": with_(n_inputs=1.7),
        "n_inputs 1.0": with_(n_inputs=1.0),
        "n_inputs true": with_(n_inputs=True),
        "sets true": with_(mfs_per_input=[True]),
        "sets float": with_(mfs_per_input=[4.0]),
        "premise string": with_(premises=[[["0.1", 0.1, 0.2, 0.3], *good["premises"][0][1:]]]),
        "premise bool": with_(premises=[[[True, 0.1, 0.2, 0.3], *good["premises"][0][1:]]]),
        "premise NaN": with_(premises="@").replace('"@"', "[[NaN, 1, 2, 3]]"),
        "consequent out of range": with_(consequents="@").replace('"@"', "[[1" + "0" * 400 + ", 0]]"),
        "ranges string": with_(input_ranges=[["0", 1]]),
        "mf_type list": with_(mf_type=["gbellmf"]),
        "not an object": "[1, 2, 3]",
        "not UTF-8": '{"format": "\udcff"}',  # written as the byte 0xff
        # 8 inputs x 10 sets: 10^8 rules; the old loader built the whole rule grid first
        "rule bomb": json.dumps(
            {
                "format": fmt,
                "n_inputs": 8,
                "mfs_per_input": [10] * 8,
                "mf_type": "gbellmf",
                "input_ranges": [[0, 1]] * 8,
                "premises": [],
                "consequents": [],
            }
        ),
    }


def test_hostile_files_are_refused_quickly_and_in_bounded_memory(tmp_path):
    import time
    import tracemalloc

    from anfis.model import MAX_FILE_BYTES

    net = ANFIS(1, 4, "psigmf", [(0.0, 0.2)])
    p = tmp_path / "net.json"
    net.save(p)
    good = json.loads(p.read_text())
    files = _hostile_files(good)
    assert len(files["rule bomb"]) < 500
    for name, text in files.items():
        q = tmp_path / "bad.json"
        q.write_text(text, encoding="utf-8", errors="surrogateescape")
        tracemalloc.start()
        t0 = time.perf_counter()
        with pytest.raises(ValueError):
            ANFIS.load(q)
        seconds = time.perf_counter() - t0
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert seconds < 1.0, name
        assert peak < 64e6, (name, peak)
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (MAX_FILE_BYTES + 1))
    with pytest.raises(ValueError, match="larger"):
        ANFIS.load(big)
    ANFIS.load(p)  # and the genuine file still loads


def test_invalid_construction():
    with pytest.raises(ValueError, match="mfs_per_input"):
        ANFIS(8, 10)  # 10^8 rules: refused before the grid is built
    with pytest.raises(ValueError, match="n_inputs"):
        ANFIS(True, 3)
    with pytest.raises(ValueError, match="mfs_per_input"):
        ANFIS(1, 1)
    with pytest.raises(ValueError, match="mf_type"):
        ANFIS(1, 3, "trimf")
    with pytest.raises(ValueError, match="input_ranges"):
        ANFIS(1, 3, input_ranges=[(1.0, 0.0)])
    net = ANFIS(2, 2)
    with pytest.raises(ValueError, match="shape"):
        net.predict(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="finite"):
        hybrid_train(ANFIS(1, 2), [0.0, np.nan], [0.0, 1.0], 3)


def test_committed_paper_nets_load_and_match_table_1():
    from anfis.policy import MODELS, ANFISPolicy, MISOPolicy

    for name, kind, sets, _epochs in PAPER_NETS:
        net = ANFIS.load(MODELS / f"{name}.json")
        assert (net.mf_type, net.mfs_per_input, net.n_rules) == (kind, [sets], sets)
    pol = ANFISPolicy.from_folder()
    obs = np.zeros((2, 21), np.float32)
    obs[:, OBS.h], obs[:, OBS.start("n")] = 0.5, 1.0
    a = pol(obs)
    assert a.shape == (2, 1) and np.all(np.isfinite(a)) and np.all(np.abs(a) <= 1)
    assert MISOPolicy.from_folder()(obs[0]).shape == (1,)


@pytest.mark.parametrize("kind,col", [("gbellmf", 0), ("gaussmf", 0), ("pimf", 1)])
def test_a_net_with_a_zero_premise_width_is_refused(tmp_path, kind, col):
    """A zero width made every membership 0/0: the net loaded and predicted NaN."""
    net = ANFIS(1, [3], kind, [(0.0, 1.0)])
    d = net.to_dict()
    prem = d["premises"][0]
    prem[1][col] = prem[1][0] if kind == "pimf" else 0.0  # pimf: b = a, a ramp of zero width
    path = tmp_path / "net.json"
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="width"):
        ANFIS.load(path)
    with pytest.raises(ValueError, match="width"):
        make_mf(kind, 3).__class__(torch.tensor(prem))


def test_the_shipped_training_data_loads_and_checks_its_shapes(tmp_path):
    """``load_dataset`` reads what ``python -m anfis.train`` writes (no pickle) and refuses a
    file with a missing array."""
    from pathlib import Path

    import numpy as np

    from anfis.data import DEFAULT_DATA, load_dataset

    shipped = Path(__file__).resolve().parents[1] / "anfis" / "models" / DEFAULT_DATA
    data = load_dataset(shipped)
    n = data["h"].shape[0]
    assert n > 0 and data["qd_n"].shape == (n, 3) and data["n"].shape == (n, 3)
    broken = {k: v for k, v in data.items() if k != "h_check"}
    np.savez(tmp_path / "broken.npz", **broken)
    with pytest.raises(ValueError, match="missing array h_check"):
        load_dataset(tmp_path / "broken.npz")
