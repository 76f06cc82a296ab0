"""RedundantPuma-v0: Gymnasium and SB3 conformance, determinism, vector = single, validation."""

from __future__ import annotations

import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

from redundant_env.envs.config import EnvConfig
from redundant_env.envs.env import RedundantPumaEnv, RedundantPumaVectorEnv
from redundant_env.layout import H_MAX, OBS
from redundant_env.simulate import simulate, summarize
from redundant_env.tasks.circle import make_task

ZERO = np.zeros(1, dtype=np.float32)


def _id(value) -> str:
    """A test id that is the same in every process (no memory address): pytest-xdist needs it."""
    return re.sub(r" at 0x[0-9a-f]+", "", repr(value))


def analytic_action(obs, alpha=100.0, s_max=8.0):
    return np.clip(np.array([alpha * H_MAX * obs[OBS.n_grad_h] / s_max], dtype=np.float32), -1, 1)


def test_make_both_ways_and_spec():
    env = gym.make("RedundantPuma-v0")
    assert env.spec.max_episode_steps == 400
    assert isinstance(env.unwrapped, RedundantPumaEnv)
    env2 = gym.make("redundant_env:RedundantPuma-v0")
    assert isinstance(env2.unwrapped, RedundantPumaEnv)
    assert env.unwrapped.dt == pytest.approx(0.01)


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        ("RedundantPuma-v0", {"task": "random", "obs_noise_q": 1e-3}),
        ("RedundantPuma-v1", {"obs_noise_q": 1e-3}),
    ],
)
def test_gymnasium_check_env(env_id, kwargs):
    from gymnasium.utils.env_checker import check_env

    # gym.make itself warns that v0 is "out of date" now that v1 is registered (Gymnasium's rule
    # for every older version; v0 stays the paper's task): the checker must add nothing else
    env = gym.make(env_id, **kwargs).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    # the only tolerated warnings: infinite bounds of the unbounded features (velocities, errors)
    other = [str(w.message) for w in caught if "infinity" not in str(w.message)]
    assert other == []


@pytest.mark.parametrize("env_id", ["RedundantPuma-v0", "RedundantPuma-v1"])
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id).unwrapped
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, warn=True)
    other = [
        str(w.message)
        for w in caught
        if "infinity" not in str(w.message) and "unbounded" not in str(w.message)
    ]
    assert other == []


def test_step_types_and_info():
    env = gym.make("RedundantPuma-v0")
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (21,)
    assert obs[OBS.h] == pytest.approx(0.6366, abs=1e-3)  # h / h_max at the start
    obs, r, te, tr, info = env.step(ZERO)
    assert type(r) is float and type(te) is bool and type(tr) is bool
    for k in (
        "tau_mean_abs",
        "tau_cmd_peak",
        "tau_norm_sq",
        "saturated_steps",
        "e_mean_abs",
        "e_sq_mean",
        "e_max",
        "h_min",
        "control_steps",
        "self_motion",
        "t",
        "termination",
    ):
        assert k in info
    assert info["control_steps"] == 10 and info["t"] == pytest.approx(0.01)


def test_no_avoidance_terminates_at_singularity_and_analytic_runs_a_lap():
    env = gym.make("RedundantPuma-v0")
    env.reset(seed=0)
    for _ in range(400):
        _, r, te, tr, info = env.step(ZERO)
        if te or tr:
            break
    assert te and not tr and info["termination"] == "torque"
    assert info["t"] == pytest.approx(1.0, abs=0.02) and r < -40
    obs, _ = env.reset()
    hmin, steps = np.inf, 0
    while True:
        obs, r, te, tr, info = env.step(analytic_action(obs))
        hmin = min(hmin, info["h_min"])
        steps += 1
        if te or tr:
            break
    assert tr and not te and steps == 400
    assert hmin > 0.25 * H_MAX


def test_info_metrics_equal_core_simulation():
    """The per-step info aggregates to what summarize() reports for the same run."""
    env = gym.make("RedundantPuma-v0").unwrapped
    env.reset(seed=0)
    infos = [env.step(np.array([0.25], dtype=np.float32))[4] for _ in range(60)]
    setup = make_task()
    rec = simulate(setup.task, setup.q_start, setup.qd_start, 0.6, self_motion=lambda t, q, qd, st: 2.0)
    s = summarize(rec)
    tau = np.mean([i["tau_mean_abs"] for i in infos], axis=0)
    np.testing.assert_allclose(tau, [s[f"mean_abs_tau_{j}"] for j in (1, 2, 3)], rtol=1e-9)
    rms = math.sqrt(np.mean([i["e_sq_mean"] for i in infos])) * 1e3
    assert rms == pytest.approx(s["rms_error_mm"], rel=1e-7)
    assert min(i["h_min"] for i in infos) == pytest.approx(s["min_h_m2"], rel=1e-12)


def _episode(env, seed, actions):
    out = [env.reset(seed=seed)[0]]
    for a in actions:
        obs, r, te, tr, _ = env.step(a)
        out.append(np.concatenate([obs, [r, te, tr]]))
        if te or tr:
            break
    return np.array(out[1:])


def test_same_seed_same_episode():
    rng = np.random.default_rng(0)
    actions = [rng.uniform(-1, 1, 1).astype(np.float32) for _ in range(60)]
    kw = {"task": "random", "obs_noise_q": 1e-3, "obs_noise_qd": 1e-2}
    a = _episode(gym.make("RedundantPuma-v0", **kw), 7, actions)
    b = _episode(gym.make("RedundantPuma-v0", **kw), 7, actions)
    c = _episode(gym.make("RedundantPuma-v0", **kw), 8, actions)
    np.testing.assert_array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


@pytest.mark.parametrize(
    "kw,T", [({"task": "random", "obs_noise_q": 1e-3, "obs_noise_qd": 1e-2}, 30), ({}, 110)]
)
def test_vector_env_reproduces_single_envs_with_autoreset(kw, T):
    """Truncation (T steps) and, in the default task, termination of sub-env 0 at the singular
    point (step 100) are both followed by a NEXT_STEP autoreset."""
    K, steps = 6, 130  # with 4-wide SIMD, sub-envs 0-3 run in vector lanes, 4-5 in the remainder loop
    venv = gym.make_vec("RedundantPuma-v0", num_envs=K, max_episode_steps=T, **kw)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    singles = [gym.make("RedundantPuma-v0", max_episode_steps=T, **kw) for _ in range(K)]
    rng = np.random.default_rng(1)
    vobs, _ = venv.reset(seed=10)
    done = [False] * K
    for i, e in enumerate(singles):
        o, _ = e.reset(seed=10 + i)
        np.testing.assert_array_equal(vobs[i], o)
    n_resets, n_terminated = 0, 0
    for _ in range(steps):
        acts = rng.uniform(-1, 1, (K, 1)).astype(np.float32)
        if not kw:
            acts[0] = 0.0  # sub-env 0 runs into the singularity and terminates
        vobs, vr, vte, vtr, vinfo = venv.step(acts)
        for i, e in enumerate(singles):
            if done[i]:
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
                n_resets += 1
            else:
                o, r, te, tr, info = e.step(acts[i])
                assert vinfo["_tau_mean_abs"][i]
                np.testing.assert_allclose(vinfo["tau_mean_abs"][i], info["tau_mean_abs"], rtol=1e-12)
                assert vinfo["termination"][i] == info["termination"]
            np.testing.assert_array_equal(vobs[i], o)
            assert vr[i] == pytest.approx(r, rel=1e-12, abs=1e-12)
            assert (bool(vte[i]), bool(vtr[i])) == (te, tr)
            done[i] = te or tr
            n_terminated += te
    assert n_resets >= K
    assert n_terminated >= (0 if kw else 1)


def test_vector_env_batched_spaces():
    venv = gym.make_vec("RedundantPuma-v0", num_envs=4)
    assert isinstance(venv.unwrapped, RedundantPumaVectorEnv)
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (4, 21) and obs.dtype == np.float32
    obs, r, te, _, info = venv.step(np.zeros((4, 1), np.float32))
    assert r.shape == (4,) and te.dtype == bool and info["tau_mean_abs"].shape == (4, 3)


@pytest.mark.parametrize(
    "bad",
    [
        np.array([np.nan], np.float32),
        np.array([np.inf]),
        np.zeros(2),
        np.zeros((1, 1)),
        "x",
        None,
        np.array([0.5 + 0.5j]),
        [0.5j],
        np.array([0.5], dtype=object),
        np.array([object()]),
        np.array([True]),
    ],
    ids=_id,
)
def test_bad_action_raises(bad):
    env = gym.make("RedundantPuma-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(bad)


@pytest.mark.parametrize(
    "bad",
    [
        np.full((2, 1), np.nan),
        np.zeros((2,)),
        np.zeros((3, 1)),
        np.full((2, 1), 0.5 + 1j),
        np.zeros((2, 1), dtype=object),
        [[0.1], [0.2, 0.3]],
    ],
    ids=_id,
)
def test_bad_vector_action_raises(bad):
    venv = RedundantPumaVectorEnv(num_envs=2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        venv.step(bad)


def test_out_of_range_action_is_clipped():
    env = gym.make("RedundantPuma-v0").unwrapped
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([5.0]))
    assert info["self_motion"] == pytest.approx(8.0)


BAD_KWARGS = [
    ("task", "circle"),
    ("radius", 0.0),
    ("radius", 0.5),
    ("period", 0.5),
    ("start_phase", 0.0),
    ("start_phase", 7.0),
    ("tangent_angle", 4.0),
    ("gap", -0.01),
    ("gap", 0.05),
    ("direction", 0),
    ("offset", 0.0),
    ("offset", 0.6),
    ("motor_inertia", "yes"),
    ("joint_limits", "on"),
    ("joint_limits", [(0, 1)]),
    ("payload", -1.0),
    ("payload", 11.0),
    ("plant_params", 3),
    ("model_params", "puma"),
    ("obs_noise_q", -0.1),
    ("obs_noise_q", 0.2),
    ("obs_noise_qd", 2.0),
    ("controller", "jacobian-transpose"),
    ("dls_lambda_max", -0.1),
    ("dls_threshold", 0.0),
    ("kp", 0.0),
    ("kv", -1.0),
    ("null_space_gain", -1.0),
    ("max_self_motion_speed", 0.0),
    ("control_dt", 0.1),
    ("frame_skip", 0),
    ("frame_skip", 2.5),
    ("reward_manipulability", -1.0),
    ("h_safe_fraction", 0.0),
    ("h_safe_fraction", 1.5),
    ("reward_error", np.nan),
    ("reward_torque", np.inf),
    ("termination_penalty", -1.0),
    ("torque_limit_factor", 0.5),
    ("max_tracking_error", 0.0),
    ("backend", "cuda"),
    ("threads", 0),
    ("threads", "many"),
    ("radius", "big"),
    ("offset", "a"),
    ("ki", 0.0),
    ("ki", 1e8),
    ("integral_limit", 0.0),
    ("adaptive_lambda", 0.0),
    ("adaptive_kd", -1.0),
    ("adaptation_gain", -1.0),
    ("payload_bound", 11.0),
    ("jparse_gamma", 1.0),
    ("jparse_gamma", 0.0),
    ("jparse_gain", -0.5),
]
BAD_V1_KWARGS = [
    ("split", "validation"),
    ("perturbed", "yes"),
    ("reward_dynamic_torque", -1.0),
    ("reward_self_motion", np.nan),
    ("reward_joint_limits", np.inf),
    ("limit_margin", 1.0),
    ("path_speed", 0.1),
]
#: v2's own options (its sensors), each out of range
BAD_V2_KWARGS = [
    ("encoder_counts", 4.0), ("velocity_cutoff_hz", -1.0), ("sensor_latency", 10), ("obstacles", 1),
    ("reward_clearance", -1.0), ("clearance_margin", 0.5),
]  # fmt: skip

#: values of the wrong type: each must give a ValueError for every option, never a TypeError
WRONG_TYPES = ["a", 1j, np.complex128(1.0), [1.0], np.array([1.0, 2.0]), object(), None]


@pytest.mark.parametrize("name,value", BAD_KWARGS)
def test_out_of_range_kwargs_raise(name, value):
    with pytest.raises(ValueError, match=name):
        RedundantPumaEnv(**{name: value})


@pytest.mark.parametrize("value", WRONG_TYPES, ids=_id)
def test_wrongly_typed_kwargs_raise_value_error(value):
    from dataclasses import fields

    from redundant_env.envs.config import EnvConfig, option_names

    defaults = {f.name: f.default for f in fields(EnvConfig)}
    for version in (0, 1):
        for name in option_names(version):
            if value is None and defaults.get(name, 0.0) is None:
                continue  # None is the documented default of plant_params and model_params
            with pytest.raises(ValueError, match=name):
                EnvConfig.from_kwargs(version, **{name: value})


def test_argument_table_is_generated_from_the_validation():
    """The documented range of each numeric option is the one the validation enforces."""
    from redundant_env.control.laws import law_options
    from redundant_env.envs.config import RANGES, arguments_markdown
    from redundant_env.envs.spec import V1, V2

    table = arguments_markdown()
    ranges = {**RANGES, **{k: o.interval for k, o in law_options().items()}}
    for name, interval in ranges.items():
        if name in V1.only:
            assert f"| `{name}` |" not in table and f"| `{name}` |" in arguments_markdown(1)
            continue
        if name in V2.only:  # v2's sensing options
            assert f"| `{name}` |" not in arguments_markdown(1) and interval.text() in arguments_markdown(2)
            EnvConfig.from_kwargs(2, **{name: interval.hi})
            continue
        assert f"| `{name}` |" in table and interval.text() in table
        hi = interval.hi
        if not interval.hi_open and name != "ki":  # ki's top is above kp · kv
            EnvConfig.from_kwargs(0, **{name: hi})  # the closed end is accepted ...
        bigger = 10 * abs(hi) + 1.0
        if not interval.allow_inf:
            with pytest.raises(ValueError, match=name):  # ... and beyond it is not
                EnvConfig.from_kwargs(0, **{name: bigger})
    assert "(0, 100000]" in table  # kp: the cap is documented, not only "> 0"
    assert RedundantPumaEnv.__doc__ is not None and table in RedundantPumaEnv.__doc__


def test_every_documented_kwarg_is_tested():
    from dataclasses import fields

    from redundant_env.envs.config import EnvConfig, option_names
    from redundant_env.envs.spec import V1, V2

    tested = {n for n, _ in BAD_KWARGS} | {n for n, _ in BAD_V1_KWARGS} | {n for n, _ in BAD_V2_KWARGS}
    assert set(option_names(0)) | set(option_names(1)) | set(option_names(2)) == tested
    assert {f.name for f in fields(EnvConfig)} - tested == {"version", "law_options"}
    assert {n for n, _ in BAD_V1_KWARGS} == set(V1.only)
    assert {n for n, _ in BAD_V2_KWARGS} == set(V2.only) - set(V1.only)


@pytest.mark.parametrize("name, value", BAD_V2_KWARGS)
def test_out_of_range_v2_kwargs_raise(name, value):
    from redundant_env.envs.env_v2 import RedundantPumaV2Env

    with pytest.raises(ValueError, match=name):
        RedundantPumaV2Env(**{name: value})


@pytest.mark.parametrize("name, value", BAD_V1_KWARGS)
def test_out_of_range_v1_kwargs_raise(name, value):
    from redundant_env.envs.env_v1 import RedundantPumaV1Env

    with pytest.raises(ValueError, match=name):
        RedundantPumaV1Env(**{name: value})


def test_each_version_rejects_the_others_options():
    from redundant_env.envs.env_v1 import RedundantPumaV1Env

    with pytest.raises(TypeError, match="unknown"):
        RedundantPumaEnv(split="test")
    with pytest.raises(TypeError, match="unknown"):
        RedundantPumaV1Env(radius=0.1)


def test_an_unstable_integral_gain_is_refused():
    """Routh–Hurwitz: s³ + Kv s² + Kp s + Ki is unstable for Ki >= Kp Kv."""
    with pytest.raises(ValueError, match="ki must be below kp"):
        RedundantPumaEnv(controller="pid", ki=16000.0)
    RedundantPumaEnv(controller="pid", ki=15999.0)
    RedundantPumaEnv(controller="pinv", ki=16000.0)  # unused by the other laws


def test_unknown_kwarg_raises():
    with pytest.raises(TypeError, match="unknown"):
        RedundantPumaEnv(radious=0.1)


def test_vector_constructor_validation():
    with pytest.raises(ValueError, match="num_envs"):
        RedundantPumaVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="max_episode_steps"):
        RedundantPumaVectorEnv(num_envs=2, max_episode_steps=0)
    with pytest.raises(ValueError, match="radius"):
        RedundantPumaVectorEnv(num_envs=2, radius=-1.0)


def test_real_joint_limits_explain_the_infeasible_task():
    with pytest.raises(ValueError, match=r"joint_limits.*177"):
        RedundantPumaEnv(joint_limits=True)
    env = RedundantPumaEnv(joint_limits=[(-4, 4), (-4, 4), (-4, 3.25)])
    env.reset(seed=0)
    for _ in range(50):
        _, _, te, _, info = env.step(np.array([1.0]))
        if te:
            break
    assert te and info["termination"] == "joint limit"


def test_model_mismatch_and_options_change_the_run():
    def run(**kw):
        env = RedundantPumaEnv(**kw)
        obs, _ = env.reset(seed=0)
        errs = []
        for _ in range(50):
            obs, _, _, _, info = env.step(analytic_action(obs))
            errs.append(info["e_max"])
        return max(errs), env

    base, _ = run()
    heavy, env2 = run(payload=2.0)
    assert env2.plant.payload == 2.0 and env2.controller.model.payload == 0.0
    assert heavy > 10 * base  # an unknown payload degrades the tracking
    no_motor, env3 = run(motor_inertia=False)
    assert not env3.plant.include_motor_inertia and no_motor != base
    _, env4 = run(controller="dls")
    assert env4.controller.dls_lambda_max == 0.002 and env4.controller.dls_threshold == 0.002


def test_random_task_suites_are_seeded_and_vary():
    from redundant_env.robot.kinematics import manipulability

    for task in ("random", "random-mismatch"):
        env = RedundantPumaEnv(task=task)
        env.reset(seed=3)
        a = (env.setup.task, env.plant)
        env.reset(seed=3)
        assert (env.setup.task, env.plant) == a
        env.reset()
        assert env.setup.task != a[0]
        # every variant passes near the interior singular family
        assert manipulability(env.setup.q_tangent) < 0.06 * H_MAX
        if task == "random":
            assert env.plant == env.controller.model
        else:
            assert env.plant.payload > 0.0 and env.controller.model.payload == 0.0


def test_gap_keeps_the_tangent_configuration_near_singular():
    """With the circle passing inside x0, h at the tangent point grows like sqrt(gap)."""
    from redundant_env.robot.kinematics import manipulability
    from redundant_env.tasks.circle import TaskConfig, make_task

    h = [manipulability(make_task(TaskConfig(gap=g)).q_tangent) / H_MAX for g in (0.0, 5e-4, 2e-3)]
    assert h[0] < 0.005 and 0.03 < h[1] < 0.08 and h[2] < 0.15
    assert h[2] / h[1] == pytest.approx(2.0, rel=0.15)  # sqrt(4)


def test_rgb_array_render_headless():
    env = gym.make("RedundantPuma-v0", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(ZERO)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] > 100 and frame.std() > 5
    venv = gym.make_vec("RedundantPuma-v0", num_envs=2, render_mode="rgb_array")
    venv.reset(seed=0)
    assert venv.render().shape == frame.shape
    env.close()


def test_human_render_runs_headless(monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    env = gym.make("RedundantPuma-v0", render_mode="human")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env.reset(seed=0)
        env.step(ZERO)
    env.close()


@pytest.mark.parametrize("vector", [False, True])
def test_render_before_reset_says_so(vector):
    from gymnasium.error import ResetNeeded

    env = (
        RedundantPumaVectorEnv(num_envs=2, render_mode="rgb_array")
        if vector
        else RedundantPumaEnv(render_mode="rgb_array")
    )
    with pytest.raises(ResetNeeded, match="reset"):
        env.render()
    with pytest.raises(ResetNeeded, match="reset"):
        env.step(np.zeros((2, 1)) if vector else ZERO)


def test_bad_render_mode_raises():
    with pytest.raises(ValueError, match="render_mode"):
        RedundantPumaEnv(render_mode="ascii")


def test_numpy_backend_runs():
    env = RedundantPumaEnv(backend="numpy")
    obs, _ = env.reset(seed=0)
    fast = RedundantPumaEnv()
    obs2, _ = fast.reset(seed=0)
    for _ in range(5):
        a = analytic_action(obs)
        obs, r, *_ = env.step(a)
        obs2, r2, *_ = fast.step(a)
    np.testing.assert_allclose(obs, obs2, rtol=1e-5, atol=1e-6)
    assert r == pytest.approx(r2, rel=1e-9)


def test_reward_threshold_and_the_numbers_the_docstring_quotes():
    """The spec's ``reward_threshold`` separates as the docstring says, on the committed
    leaderboard, and the returns it quotes are the leaderboard's."""
    import json
    from pathlib import Path

    from redundant_env.envs.spec import V0

    spec = gym.spec("RedundantPuma-v0")
    assert spec.reward_threshold == V0.reward_threshold == 390.0
    board = Path(__file__).resolve().parent.parent / "leaderboards" / "RedundantPuma-v0.json"
    ret = {n: r["aggregate"]["return"][0] for n, r in json.loads(board.read_text())["policies"].items()}
    solved = {n for n, v in ret.items() if v >= spec.reward_threshold}
    assert {"analytic-gradient", "anfis", "constant-drift"} <= solved
    assert not {"damped-least-squares", "no-avoidance", "random"} & solved
    doc = RedundantPumaEnv.__doc__
    for name in ("analytic-gradient", "anfis", "damped-least-squares", "no-avoidance", "constant-drift"):
        assert f"({ret[name]:.1f})" in doc, name


@pytest.mark.parametrize("env_id", ["RedundantPuma-v0", "RedundantPuma-v1"])
def test_is_success_at_the_end_is_the_leaderboards_success(env_id):
    """``info["is_success"]`` (as Gymnasium-Robotics and panda-gym set it; SB3 logs it as the
    success rate) at an episode's last step is the leaderboard's success."""
    from baselines.policies import AnalyticGradientPolicy, ConstantPolicy, NoAvoidancePolicy
    from baselines.scoring.v1_scoring import rollout

    v1 = env_id.endswith("v1")
    policies = [AnalyticGradientPolicy(300.0 if v1 else 75.0), NoAvoidancePolicy(), ConstantPolicy(0.03)]
    seeds = list(range(3))
    for policy in policies:
        ends = []
        for seed in seeds:
            env = gym.make(env_id)
            obs, _ = env.reset(seed=seed, options={"task_seed": seed} if v1 else None)
            done, so_far = False, True
            while not done:
                obs, _, te, tr, info = env.step(policy(obs))
                done = te or tr
                assert info["is_success"] in (True, False) and not (info["is_success"] and not so_far)
                so_far = info["is_success"]  # once failed, failed for the rest of the episode
            ends.append(info["is_success"])
            if te:
                assert info["is_success"] is False
        if v1:
            assert ends == [e["success"] for e in rollout(policy, seeds, split="train")], policy.name
        else:  # v0: the lap completed (no avoidance terminates at the singular configuration)
            assert ends == [policy.name != "no-avoidance"] * len(seeds), (policy.name, ends)
    venv = gym.make_vec(env_id, num_envs=2)
    venv.reset(seed=0)
    _, _, _, _, info = venv.step(np.zeros((2, 1), np.float32))
    assert info["is_success"].dtype == bool and info["_is_success"].all()


@pytest.mark.parametrize("copier", ["pickle", "deepcopy"])
@pytest.mark.parametrize("controller", ["pinv", "dls", "pid", "adaptive"])
@pytest.mark.parametrize("env_id", ["RedundantPuma-v0", "RedundantPuma-v1"])
def test_a_copied_env_continues_bit_for_bit(env_id, controller, copier):
    """``pickle`` and ``copy.deepcopy`` of a running env (the engine holds its compiled module):
    the copy's next 200 steps equal the original's, bit for bit (planners and rollouts from a
    saved state depend on it); noise and a random task exercise every random stream."""
    import copy
    import pickle

    task = {"task": "random-mismatch"} if env_id.endswith("v0") else {"perturbed": True}
    kw = {"obs_noise_qd": 0.02, **task}
    env = gym.make(env_id, controller=controller, render_mode="rgb_array", **kw)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        env.step(rng.uniform(-0.3, 0.3, 1).astype(np.float32))
    env.render()
    twin = pickle.loads(pickle.dumps(env)) if copier == "pickle" else copy.deepcopy(env)
    for _ in range(200):
        a = rng.uniform(-0.3, 0.3, 1).astype(np.float32)
        got, want = twin.step(a), env.step(a)
        np.testing.assert_array_equal(got[0], want[0])
        assert got[1:4] == want[1:4]
        for k, v in want[4].items():
            np.testing.assert_array_equal(got[4][k], v)
        if want[2] or want[3]:
            twin.reset(seed=5), env.reset(seed=5)
    np.testing.assert_array_equal(twin.render(), env.render())
    np.testing.assert_array_equal(twin.unwrapped.episode_totals, env.unwrapped.episode_totals)


def test_a_copied_vector_env_continues_bit_for_bit():
    """70 arms over three blocks, through autoresets (which rewrite the block-major rows)."""
    import copy

    venv = gym.make_vec("RedundantPuma-v1", num_envs=70, perturbed=True)
    venv.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(10):
        venv.step(rng.uniform(-1, 1, (70, 1)).astype(np.float32))
    twin = copy.deepcopy(venv)
    for _ in range(300):  # random actions end many episodes: the autoresets place new tasks
        a = rng.uniform(-1, 1, (70, 1)).astype(np.float32)
        got, want = twin.step(a), venv.step(a)
        for x, y in zip(got[:4], want[:4], strict=True):
            np.testing.assert_array_equal(x, y)
