"""``rhex-gym library``: periodic gaits over speed by continuation, with the linear design at each.

Under ``[plant] body = "pitching"`` (configs/pitching.toml) the linear design at each Table 3 preset's
period-1 pitching gait instead (``rhex_gym.control.pitching_designs``, ``src/pitching/control.rs``), and with
``--speeds`` the continuation of each seed's pitching gait in t_c and the gait at each speed
(``rhex_gym.control.pitching_library``, ``src/pitching/library.rs``); ``--plot`` is refused by name there,
``--no-design`` only without ``--speeds``, and ``--seeds`` names the presets."""

from __future__ import annotations

import json
import pathlib

from rhex_gym import ConfigError, analysis, control, presets
from rhex_gym.commands.flags import names, out_dir
from rhex_gym.io import write_json

HELP = "gait library over speed (continuation in t_c from Table 3 seeds) with the LQR design at each speed"


def add_parser(sub) -> None:
    p = sub.add_parser("library", help=HELP, description=HELP)
    p.add_argument("--speeds", help="lo:hi:n or a list, m/s (default 0.3:1.2:19; under the pitching body no default: "
                   "without it the design at each seed gait)")
    p.add_argument(
        "--seeds", type=names(tuple(g["name"] for g in presets()), "seed presets"),
        help="seed presets (default slow_walking,jogging); under the pitching body the presets designed at "
        "(default slow_walking,medium_walking,jogging,running)"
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


def _kick(k: dict) -> str:
    # A section with another stance pattern than the design's has no distance (JSON null).
    last = k["distance"][-1] if k["distance"] else float("nan")
    last = f"{last:9.1e}" if last is not None else "  pattern"
    return f"{len(k['distance']):3d} {k['end']:<10}{last} {'recovered' if k['recovered'] else 'not back':<9}"


def format_pitching(doc: dict) -> str:
    """The pitching body's designs (schema rhex-gym.library.pitching/1), one line a gait, then each kick run."""
    b = doc["body"]
    lines = [
        f"{doc['note']}.",
        f"body: I = {b['inertia']} kg m^2, d = {b['hip_spacing']} m, lock_pitch = {str(b['lock_pitch']).lower()}; "
        f"kicks: multiples of the paper's kick {doc['kick']} (dv m/s, d delta rad, d tau s), both signs; recovered = "
        f"{doc['strides']} strides survived and the last section within {doc['recovered_tol']:g} of x*",
    ]
    head = (
        f"{'gait':<15}{'m/s':>7}{'pitch amp.':>11}  {'stance':<13}{'n':>3}{'|lambda| open':>14}{'closed (LQR)':>13}"
        f"{'rank':>7}{'precision':>10}  recovered open / closed"
    )
    lines += [head, "-" * len(head)]
    for e in doc["gaits"]:
        if not e["found"]:
            lines.append(f"{e['gait']:<15}{e['note'][:160]}")
            continue
        d = e.get("design")
        if d is None:
            lines.append(f"{e['gait']:<15}{e['speed']:7.3f} design failed: {e['design_error']}")
            continue
        ko, kc = d["open_loop_kicks"], d["closed_loop_kicks"]
        c = d["controllability"]
        back = [f"{sum(k['recovered'] for k in runs)}/{len(runs)}" for runs in (ko, kc)]
        lines.append(
            f"{e['gait']:<15}{e['speed']:7.3f}{e['pitch_amplitude']:11.4f}  {d['stance_at_section']:<13}"
            f"{len(d['x']):3d}{_abs(d['open_loop'][0]):14.4f}{_abs(d['closed_loop'][0]):13.4f}"
            f"{c['rank']:>4}/{c['dimension']:<2}{d['precision']:10.1e}  {back[0]} / {back[1]}"
        )
    for e in doc["gaits"]:
        d = e.get("design")
        if not d:
            continue
        lines.append(f"{e['gait']}: kick runs (size: open loop | closed loop; strides, end, last distance to x*)")
        for ko, kc in zip(d["open_loop_kicks"], d["closed_loop_kicks"]):
            lines.append(f"  {ko['size']:+.2f}: {_kick(ko)} | {_kick(kc)}")
    return "\n".join(lines)


def format_pitching_library(doc: dict) -> str:
    """The pitching body's library over speed (schema rhex-gym.library.pitching.speeds/1): one line a target
    speed, then each branch."""
    b = doc["body"]
    head = (
        f"{'v*':>6} {'branch':<15}{'t_c':>7}{'m/s':>8}{'pitch amp.':>11}{'|lambda| open':>14}{'closed (LQR)':>13}"
        f"{'rank':>7}"
    )
    lines = [f"pitching body: I = {b['inertia']} kg m^2, d = {b['hip_spacing']} m, lock_pitch = "
             f"{str(b['lock_pitch']).lower()}; branches in t_c over {doc['t_range']} s from each seed's period-1 "
             "pitching gait", head, "-" * len(head)]
    for e in doc["entries"]:
        if not e["found"]:
            lines.append(f"{e['target_speed']:6.3f} no gait: {e['note'][:100]}")
            continue
        p, d = e["point"], e.get("design")
        closed = f"{_abs(d['closed_loop'][0]):.3f}" if d else "-"
        rank = f"{d['controllability']['rank']}/{d['controllability']['dimension']}" if d else "-"
        lines.append(
            f"{e['target_speed']:6.3f} {e['branch']:<15}{p['t_c']:7.4f}{p['speed']:8.4f}{p['pitch_amplitude']:11.4f}"
            f"{p['eigenvalues_abs'][0]:14.3f}{closed:>13}{rank:>7}{'' if p['stable'] else '  UNSTABLE'}"
            + (f"  design failed: {e['design_error']}" if e.get("design_error") else "")
        )
    for br in doc["branches"]:
        sp = [q["speed"] for q in br["points"]]
        lines.append(
            f"branch {br['seed']} (stance {br['stance_at_section']}): t_c {br['points'][0]['t_c']:.3f}-"
            f"{br['points'][-1]['t_c']:.3f} s, speed {min(sp):.3f}-{max(sp):.3f} m/s, folds at t_c "
            f"{br['folds'] or 'none'}; ends: {br['ends'][0]}; {br['ends'][1]}"
        )
    for seed, why in doc["seeds_without_gait"]:
        lines.append(f"seed {seed}: no period-1 pitching gait ({why[:120]})")
    return "\n".join(lines)


def pitching_main(args) -> int:
    if args.speeds is not None:
        if args.plot:
            raise ConfigError('--plot: not available under plant.body = "pitching"')
        speeds = control.parse_speeds(args.speeds)
        if not speeds:
            raise ConfigError(f"--speeds = {args.speeds!r} gives no speed (lo:hi:n needs n >= 1)")
        doc = control.pitching_library(speeds, args.config, args.seeds or control.PITCHING_GAITS,
                                       design=not args.no_design)
        print(json.dumps(doc, indent=2) if args.json else format_pitching_library(doc))
        return 0
    given = [f for f, v in (("--no-design", args.no_design), ("--plot", args.plot)) if v]
    if given:
        raise ConfigError(
            f"{', '.join(given)}: not available under plant.body = \"pitching\" without --speeds (rhex-gym library "
            "then gives the linear design at each Table 3 gait's pitching gait)"
        )
    doc = control.pitching_designs(args.config, args.seeds or control.PITCHING_GAITS)
    print(json.dumps(doc, indent=2) if args.json else format_pitching(doc))
    return 0


def main(args) -> int:
    if args.config is not None and analysis.body_of(args.config) == "pitching":
        return pitching_main(args)
    args.speeds = "0.3:1.2:19" if args.speeds is None else args.speeds
    args.seeds = list(control.LIBRARY_SEEDS) if args.seeds is None else args.seeds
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
