"""The options' allowed ranges and their documentation (the docs' argument table and the
validation of :class:`redundant_env.envs.config.EnvConfig` read both from here)."""

from __future__ import annotations

import math

from ..options import Interval

__all__ = ["BACKENDS", "DOCS", "FRAME_SKIP", "OFFSET_MAX", "RANGES", "SPLIT_NAMES", "TASKS", "choices"]

TASKS = ("default", "random", "random-mismatch")
SPLIT_NAMES = ("train", "test")
BACKENDS = ("auto", "numba", "numpy")
FRAME_SKIP = (1, 100)
OFFSET_MAX = 0.5

#: The numeric options and their allowed ranges (validation and the docs' argument table).
RANGES: dict[str, Interval] = {
    "radius": Interval(0.02, 0.3),
    "period": Interval(1.0, 20.0),
    "start_phase": Interval(0.05, 2 * math.pi, hi_open=True),
    "tangent_angle": Interval(-math.pi, math.pi),
    "gap": Interval(0.0, 0.05, hi_open=True),
    "payload": Interval(0.0, 10.0),
    "obs_noise_q": Interval(0.0, 0.1),
    "obs_noise_qd": Interval(0.0, 1.0),
    "kp": Interval(0.0, 1e5, lo_open=True),
    "kv": Interval(0.0, 1e4, lo_open=True),
    "null_space_gain": Interval(0.0, 1e3),
    "max_self_motion_speed": Interval(0.0, 100.0, lo_open=True),
    "control_dt": Interval(1e-4, 5e-3),
    "reward_manipulability": Interval(0.0, 1e6),
    "h_safe_fraction": Interval(0.0, 1.0, lo_open=True),
    "reward_error": Interval(0.0, 1e6),
    "reward_torque": Interval(0.0, 1e6),
    "termination_penalty": Interval(0.0, 1e6),
    "torque_limit_factor": Interval(1.0, 1e6, allow_inf=True),
    "max_tracking_error": Interval(0.0, 1.0, lo_open=True, allow_inf=True),
    "reward_dynamic_torque": Interval(0.0, 1e6),
    "reward_self_motion": Interval(0.0, 1e6),
    "reward_joint_limits": Interval(0.0, 1e6),
    "limit_margin": Interval(0.0, 1.0, hi_open=True),
    "path_speed": Interval(0.25, 4.0),
    "encoder_counts": Interval(16.0, 1e12, allow_inf=True),
    "velocity_cutoff_hz": Interval(0.1, 1e5, allow_inf=True),
    "reward_clearance": Interval(0.0, 1e6),
    "clearance_margin": Interval(0.0, 0.3, lo_open=True),
}


def choices(values: tuple[str, ...]) -> str:
    """``values`` as the argument table writes a choice."""
    return ", ".join(f"`{v!r}`" for v in values)


#: ``(unit, range, meaning)`` of every option, in table order; numeric ranges come from
#: :data:`RANGES`, so the table and the validation cannot disagree.
DOCS: dict[str, tuple[str, str, str]] = {
    "task": ("", choices(TASKS), "the paper's task from the options below, or a held-out suite"),
    "radius": ("m", "", "circle radius"),
    "period": ("s", "", "time for one lap"),
    "start_phase": ("rad", "", "path angle between the start and the tangent point"),
    "tangent_angle": ("rad", "", "polar angle of the tangent point seen from the shoulder"),
    "gap": ("m", "", "the circle passes this far inside the singular point"),
    "direction": ("", "+1 or -1", "counter-clockwise (+1) or clockwise in the x–z plane"),
    "offset": (
        "rad",
        f"0 < abs < {OFFSET_MAX:g}",
        "θ5 offset from `q0` of the configuration the start is traced back from",
    ),
    "motor_inertia": ("", "bool", "reflected rotor inertias in plant and model"),
    "joint_limits": (
        "rad",
        "bool or 3 (lo, hi) pairs",
        "True: the real PUMA ranges (the paper's task then cannot start: `ValueError`)",
    ),
    "payload": ("kg", "", "point mass at the flange, unknown to the controller"),
    "plant_params": ("", "`PumaParams` or None", "the simulated robot (None: the controller's model)"),
    "model_params": ("", "`PumaParams` or None", "the controller's model (None: AKB 1986)"),
    "obs_noise_q": ("rad", "", "std of the joint-angle noise in the observation"),
    "obs_noise_qd": ("rad/s", "", "std of the joint-velocity noise in the observation"),
    "controller": ("", "", "the tracking law (`redundant_env.control.laws`; docs: Control)"),
    "kp": ("s⁻²", "", "task-space position gain"),
    "kv": ("s⁻¹", "", "task-space velocity gain"),
    "null_space_gain": ("s⁻¹", "", "gain `K_n` of the null-space velocity servo"),
    "max_self_motion_speed": ("rad/s", "", "the self-motion speed of action 1"),
    "control_dt": ("s", "", "control and RK4 integration step"),
    "frame_skip": ("", f"int in [{FRAME_SKIP[0]}, {FRAME_SKIP[1]}]", "control steps per agent step"),
    "reward_manipulability": ("", "", "reward weight `w_h` of the manipulability term"),
    "h_safe_fraction": ("", "", "manipulability (fraction of `h_max`) above which it earns no more"),
    "reward_error": ("", "", "reward weight `w_e` of the RMS tracking error (per mm)"),
    "reward_torque": ("", "", "reward weight `w_τ` of the normalised torque effort"),
    "termination_penalty": ("", "", "subtracted on a terminating step"),
    "torque_limit_factor": ("", "", "termination: commanded torque over this many actuator limits"),
    "max_tracking_error": ("m", "", "termination: tracking-error bound"),
    "backend": ("", choices(BACKENDS), "compiled kernels or the numpy fallback"),
    "threads": (
        "",
        "`'auto'` or an int ≥ 1",
        "threads of the compiled step: `'auto'` measures whether threads pay here (`1`: serial)",
    ),
    "split": (
        "",
        choices(SPLIT_NAMES),
        "the task seeds drawn at reset (`redundant_env.tasks.suite.SPLITS`)",
    ),
    "perturbed": ("", "bool", "perturbed plant: masses and inertias × U(0.9, 1.1), payload U(0, 1) kg"),
    "reward_dynamic_torque": ("", "", "weight of the torque beyond gravity compensation"),
    "reward_self_motion": ("", "", "weight of the self-motion effort `(s / s_max)²`"),
    "reward_joint_limits": ("", "", "weight of the joint-limit barrier"),
    "limit_margin": ("", "", "barrier start, as a fraction of each joint's half-range"),
    "path_speed": ("", "", "each task's path run this many times faster: the same curve, period ÷ factor"),
    "encoder_counts": ("", "", "encoder counts per joint turn of the measured angles (`inf`: exact)"),
    "velocity_cutoff_hz": ("Hz", "", "cut-off of the filter on the counts' differences (`inf`: none)"),
    "sensor_latency": (
        "control steps",
        "int in [0, `frame_skip`)",
        "the observation is the measurement this many control steps before the agent step's end",
    ),
    "obstacles": ("", "bool", "the obstacle variant: discs in the arm's plane, contact ends the episode"),
    "reward_clearance": ("", "", "weight of the clearance barrier (0 without obstacles)"),
    "clearance_margin": ("m", "", "the clearance at which the clearance barrier starts"),
}
