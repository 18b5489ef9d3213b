"""``rhex-gym perf`` (alias ``rhex-gym bench``): time the core, the Gymnasium and SB3 envs and the SciPy
reference side by side. The work is in :mod:`rhex_gym.perf`; this module only parses and prints. (The
RL baselines are ``rhex-gym benchmark``.)"""

from __future__ import annotations

import json
import sys

HELP = "time the core, the Gymnasium and SB3 envs and the SciPy reference side by side (docs/BENCHMARKS.md)"


def add_parser(sub) -> None:
    p = sub.add_parser("perf", aliases=["bench"], help=HELP, description=HELP)
    p.add_argument("--json", action="store_true", help="print the results as JSON (keys in docs/BENCHMARKS.md)")
    p.add_argument("--quick", action="store_true", help="a short run (well under a minute): fewer rounds and settings")
    p.add_argument(
        "--reference",
        "--benchmarks",  # its first name
        dest="reference",
        metavar="DIR",
        help="folder with scipy_model.py and scipy_bench.py (default: $RHEX_GYM_REFERENCE or ./reference)",
    )
    p.add_argument(
        "--criterion",
        metavar="DIR",
        help="criterion results of `cargo bench --bench core`, for the RHS-alone time (default: ./target/criterion)",
    )
    p.add_argument(
        "--workload",
        action="store_true",
        help="add the training-workload section: PPO against a zero-cost VecEnv, the stride by action "
        "distribution through each layer, resets (docs/BENCHMARKS.md, Training workload)",
    )
    p.add_argument("--only-workload", action="store_true", help="the training-workload section alone")
    p.add_argument("--policy", metavar="RUN", help="a training run directory: its policy joins the workload's actions")
    p.add_argument(
        "--ppo-config", metavar="YAML", help="the PPO config of the workload section (default: ./configs/ppo.yaml)"
    )
    p.set_defaults(run=main)


def main(args) -> int:
    from rhex_gym import perf

    r = perf.run(
        quick=args.quick,
        reference=args.reference,
        criterion=args.criterion,
        log=sys.stderr,
        workload=args.workload or args.only_workload or args.policy is not None,
        stride=not args.only_workload,
        policy=args.policy,
        ppo_config=args.ppo_config,
    )
    print(json.dumps(r, indent=2) if args.json else perf.format_report(r))
    return 0
