"""``rhex-gym analyze``: periodic gait, eigenvalues and perturbation recovery (paper Sec. 3)."""

from __future__ import annotations

import json
import pathlib

from rhex_gym import analysis, presets
from rhex_gym.commands import add_plant_options
from rhex_gym.commands.flags import out_dir

HELP = "periodic gait, stride-map eigenvalues and perturbation recovery of a gait"


def add_parser(sub) -> None:
    p = sub.add_parser("analyze", help=HELP, description=HELP)
    p.add_argument("--gait", help="preset name, or 'all' for the paper's four gaits (default: the config's gait)")
    add_plant_options(p)
    p.add_argument("--json", action="store_true", help="print the result as JSON (a list for --gait all)")
    p.add_argument("--plot", type=out_dir, metavar="DIR", help="write Figs. 9-11 as PNG into DIR")
    p.set_defaults(run=main)


def _recovery_text(r: dict) -> str:
    p = r["perturbation"]
    what = f"dv={p['speed']:+.2f} dδ={p['heading']:+.2f} dτ={p['phase']:+.3f}"
    return f"{what}: " + (f"{r['strides']} strides" if r["strides"] is not None else r["outcome"])


def format_pitching(r: dict) -> str:
    """A gait under the pitching body (schema rhex-gym.analyze.pitching/1) beside the point model's."""
    b, pm = r["body"], r["point_model"]
    robot = f", robot {r['robot_speed']:.2f} m/s" if r["robot_speed"] is not None else ""
    lines = [f"{r['gait']} (LO rule {r['lo_rule']}; pitching body I = {b['inertia']} kg m^2, d = {b['hip_spacing']} m, "
             f"L = {b['length']} m{', pitch locked' if b['lock_pitch'] else ''}{robot})"]
    if pm["periodic"]:
        eig = ", ".join(f"{m:.4f}" for m in pm["eigenvalues_abs"])
        lines.append(f"  point model:  period {pm['period_strides']}, {pm['mean_speed']:.4f} m/s, stride period "
                     f"{pm['stride_period']:.4f} s, |eigenvalues| {eig}")
    else:
        lines.append(f"  point model:  no periodic gait ({pm['note']})")
    if not r["periodic"]:
        lines.append(f"  pitching:     {r['note']}")
        run = r.get("run")
        if run:
            amp = max(run["amplitude"], default=0.0)
            lines.append(f"                from the preset's start: {run['end']} after {run['strides']} strides, "
                         f"largest pitch amplitude {amp:.3f} rad")
        return "\n".join(lines)
    eig = ", ".join(f"{m:.4f}" for m in r["eigenvalues_abs"])
    lo, hi = r["pitch_range"]
    stable = "stable" if r["stable"] else "NOT stable"
    lines += [
        f"  pitching:     period 1, {r['mean_speed']:.4f} m/s, stride period {r['stride_period']:.4f} s, pitch "
        f"{lo:+.4f}..{hi:+.4f} rad (amplitude {r['pitch_amplitude']:.4f}), Newton residual {r['residual']:.1e}",
        f"                |eigenvalues| {eig}   (±{r['eigen_precision']:.1e}; {stable}); stance at the section: "
        f"{r['stance_at_section']}",
    ]
    return "\n".join(lines)


def format_result(r: dict) -> str:
    if r.get("schema") == "rhex-gym.analyze.pitching/1":
        return format_pitching(r)
    lines = [f"{r['gait']} (LO rule {r['lo_rule']})"]
    if not r["periodic"]:
        return "\n".join(lines + [f"  no periodic gait found: {r['note']}"])
    fp = ", ".join(f"{k}={v:.6g}" for k, v in zip(r["fixed_point"]["labels"], r["fixed_point"]["values"]))
    robot = f" (robot {r['robot_speed']:.2f})" if r["robot_speed"] is not None else ""
    lines += [
        f"  period {r['period_strides']} stride(s), mean speed {r['mean_speed']:.4f} m/s{robot}, "
        f"stride period {r['stride_period']:.4f} s",
        f"  fixed point: {fp}   (Newton residual {r['residual']:.1e})",
        "  |eigenvalues|: " + ", ".join(f"{m:.4f}" for m in r["eigenvalues_abs"])
        + f"   (±{r['eigen_precision']:.1e}; {'stable' if r['stable'] else 'NOT stable'})",
        "  recovery to within 1%: " + "; ".join(_recovery_text(x) for x in r["recovery"]),
    ]
    if r.get("note"):
        lines.append(f"  note: {r['note']}")
    return "\n".join(lines)


def plots(results: list[dict], out: str, config=None) -> list[pathlib.Path]:
    from rhex_gym import plots as P

    made = []
    for r in results:
        if r["periodic"]:
            made.append(P.fig9(r, pathlib.Path(out) / f"fig9_{r['gait']}.png", config))
    if len(results) > 1:
        made.append(P.fig10(results, presets(), pathlib.Path(out) / "fig10_speed_vs_tc.png"))
    made.append(P.fig11(results, pathlib.Path(out) / "fig11_eigenvalues.png"))
    return made


def main(args) -> int:
    gaits = list(analysis.PAPER_GAITS) if args.gait == "all" else [args.gait]
    if args.gait is None and args.config is None:
        gaits = ["jogging"]
    results = [analysis.analyze(g, args.lo_rule, args.config) for g in gaits]
    if args.json:
        print(json.dumps(results if args.gait == "all" else results[0], indent=2))
    else:
        print("\n\n".join(format_result(r) for r in results))
    if args.plot and any(r.get("schema") == "rhex-gym.analyze.pitching/1" for r in results):
        from rhex_gym import plots as P

        # Figs. 9-11 are the point model's; under the pitching body each gait's stride beside the point model's.
        for r in results:
            trace = analysis.pitching_trace(r["gait"], args.config)
            path = P.pitching_stride(trace, pathlib.Path(args.plot) / f"pitching_{r['gait']}.png")
            print(f"wrote {path}")
    elif args.plot:
        for p in plots(results, args.plot, args.config):
            print(f"wrote {p}")
    return 0
