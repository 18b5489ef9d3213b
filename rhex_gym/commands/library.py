"""``rhex-gym library``: periodic gaits over speed by continuation, with the linear design at each."""

from __future__ import annotations

import json
import pathlib

from rhex_gym import ConfigError, control, presets
from rhex_gym.commands.flags import names, out_dir
from rhex_gym.io import write_json

HELP = "gait library over speed (continuation in t_c from Table 3 seeds) with the LQR design at each speed"


def add_parser(sub) -> None:
    p = sub.add_parser("library", help=HELP, description=HELP)
    p.add_argument("--speeds", default="0.3:1.2:19", help="lo:hi:n or a list, m/s (default 0.3:1.2:19)")
    p.add_argument(
        "--seeds", type=names(tuple(g["name"] for g in presets()), "seed presets"),
        default=",".join(control.LIBRARY_SEEDS), help="seed presets (default slow_walking,jogging)"
    )
    p.add_argument("--config", help="plant config TOML")
    p.add_argument("--no-design", action="store_true", help="skip the linear design (A, B, LQR) at each speed")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--plot", type=out_dir, metavar="DIR", help="write library.png (and library.json) into DIR")
    p.set_defaults(run=main)


def run(speeds, seeds, config=None, design=True) -> dict:
    doc = control.library(speeds, config, seeds)
    if design:
        for e in doc["entries"]:
            if e["found"]:
                p = e["point"]
                d = control.linear_design(p["x"], p["gait"], config=config)
                e["design"] = {
                    k: d[k] for k in ("K", "closed_loop", "open_loop", "precision", "controllability", "basin")
                }
    return doc


def _abs(c) -> float:
    return (c[0] ** 2 + c[1] ** 2) ** 0.5


def format_table(doc: dict) -> str:
    head = (
        f"{'v*':>6} {'branch':<13}{'t_c':>7} {'x* (v, delta, tau[, p_rel])':<36}{'|lambda| open':>14}"
        f"{'closed (LQR)':>13}{'CoT':>7}  rank"
    )
    lines = [head, "-" * len(head)]
    for e in doc["entries"]:
        if not e["found"]:
            lines.append(f"{e['target_speed']:6.3f} no gait: {e['note'][:80]}")
            continue
        p = e["point"]
        x = ", ".join(f"{v:.4g}" for v in p["x"])
        d = e.get("design")
        closed = f"{_abs(d['closed_loop'][0]):.3f}" if d else "-"
        rank = f"{d['controllability']['rank']}/{d['controllability']['dimension']}" if d else "-"
        lam = p["eigenvalues_abs"][0]
        lines.append(
            f"{e['target_speed']:6.3f} {e['branch']:<13}{p['t_c']:7.4f} {x:<36}{lam:14.3f}{closed:>13}"
            f"{p['cost_of_transport']:7.2f}  {rank}{'' if p['stable'] else '  UNSTABLE'}"
        )
    for b in doc["branches"]:
        sp = [q["speed"] for q in b["points"]]
        lines.append(
            f"branch {b['seed']}: t_c {b['points'][0]['t_c']:.3f}-{b['points'][-1]['t_c']:.3f} s, "
            f"speed {min(sp):.3f}-{max(sp):.3f} m/s, folds at t_c {b['folds'] or 'none'}; "
            f"ends: {b['ends'][0]}; {b['ends'][1]}"
        )
    return "\n".join(lines)


def plot(doc: dict, out: pathlib.Path) -> pathlib.Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    for b in doc["branches"]:
        tc = [p["t_c"] for p in b["points"]]
        v = [p["speed"] for p in b["points"]]
        lam = [p["eigenvalues_abs"][0] for p in b["points"]]
        ax[0].plot(tc, v, "-", label=f"branch from {b['seed']}")
        ax[1].plot(v, lam, "-", label=f"open loop, {b['seed']}")
        ax[2].plot(v, [p["cost_of_transport"] for p in b["points"]], "-", label=b["seed"])
        for f in b["folds"]:
            ax[0].axvline(f, color="grey", ls=":", lw=0.8)
    found = [e for e in doc["entries"] if e["found"]]
    ax[0].plot([e["point"]["t_c"] for e in found], [e["target_speed"] for e in found], "ko", ms=4, label="library")
    if found and "design" in found[0]:
        ax[1].plot(
            [e["target_speed"] for e in found],
            [_abs(e["design"]["closed_loop"][0]) for e in found],
            "ks",
            ms=4,
            label="closed loop (LQR, predicted)",
        )
    ax[1].axhline(1.0, color="r", lw=0.8)
    ax[0].set(xlabel="t_c (s)", ylabel="mean speed (m/s)", title="period-1 gaits")
    ax[1].set(xlabel="mean speed (m/s)", ylabel="max |eigenvalue|", title="stride-map stability")
    ax[2].set(xlabel="mean speed (m/s)", ylabel="cost of transport", title="electrical CoT")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(args) -> int:
    speeds = control.parse_speeds(args.speeds)
    if not speeds:
        raise ConfigError(f"--speeds = {args.speeds!r} gives no speed (lo:hi:n needs n >= 1)")
    seeds = args.seeds
    doc = run(speeds, seeds, args.config, design=not args.no_design)
    print(json.dumps(doc, indent=2) if args.json else format_table(doc))
    if args.plot:
        out = pathlib.Path(args.plot)
        write_json(out / "library.json", doc)
        print(f"wrote {plot(doc, out / 'library.png')}")
    return 0
