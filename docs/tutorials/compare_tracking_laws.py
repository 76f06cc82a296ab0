"""Tutorial: compare the tracking laws when the arm carries a payload its controller does not know.

    python docs/tutorials/compare_tracking_laws.py [--payload 1.0] [--tasks 60]

The same self-motion policy (the multi-criterion law) runs on the same test tasks under each
registered tracking law (``controller=``: computed torque with the nominal model, ``pinv``; with
integral action, ``pid``; Slotine–Li adaptive, ``adaptive``), with a point mass of ``--payload``
kg at the flange that only the simulated plant has. Computed torque with a wrong model leaves a
tracking error that integral action and adaptation reduce; the table gives each law's return,
RMS tracking error, the torque beyond gravity compensation (``tau_dyn_sq``, the reward's
dynamic-torque term) and success.
"""

from __future__ import annotations

import argparse

from baselines.policies import MultiCriterionPolicy
from baselines.scoring.score import score
from redundant_env.control import laws


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--payload", type=float, default=1.0, help="kg, unknown to the controller")
    ap.add_argument("--tasks", type=int, default=60, help="how many of the 60 test tasks")
    args = ap.parse_args(argv)

    print(f"payload {args.payload} kg, {args.tasks} test tasks, the multi-criterion self-motion\n")
    print("| controller | return IQM [95 % CI] | RMS error (mm) | τ beyond gravity | success |")
    print("|---|---|---|---|---|")
    for name in ("pinv", "pid", "adaptive"):
        env_kwargs = {"controller": name, "payload": args.payload}
        result = score(MultiCriterionPolicy(), name=name, tasks=args.tasks, env_kwargs=env_kwargs)
        s, (lo, hi) = result.summary, result.summary["return_ci"]
        print(
            f"| {name} | {s['return_iqm']:.1f} [{lo:.1f}, {hi:.1f}] | {s['rms_error_mm']:.3f} "
            f"| {s['tau_dyn_sq']:.4f} | {s['success']:.2f} |"
        )
    print(f"\nregistered laws: {', '.join(laws.LAWS)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
