"""``rhex-gym atlas``: a grid over two gait parameters mapping existence and stability of gaits.

Under the pitching body (``[plant] body = "pitching"``) each cell is the pitching stride map's period-1 gait
(src/pitching/atlas.rs): the point cells' keys plus the pitching ones, and the result file says
``"body_model": "pitching"``.

The work is :func:`rhex_gym.analysis.atlas`: rows are computed in parallel in the Rust core; with
``--out`` every finished row is written to the file at once (atomically), and a run started again with
the same ``--out`` and axes resumes after the last finished row instead of starting over.
"""

from __future__ import annotations

import pathlib

from rhex_gym import analysis
from rhex_gym.analysis import Axis
from rhex_gym.commands import add_plant_options
from rhex_gym.commands.flags import THREADS, THREADS_HELP, out_dir, out_file

HELP = "sweep two gait parameters and map stable periodic gaits (period, speed, |eigenvalue|)"


def add_parser(sub) -> None:
    p = sub.add_parser("atlas", help=HELP, description=HELP)
    p.add_argument("--x", default="t_c:0.3:1.0:40", help="x axis name:lo:hi:n (default t_c:0.3:1.0:40)")
    p.add_argument("--y", default="phi_s:0.3:1.2:40", help="y axis name:lo:hi:n (default phi_s:0.3:1.2:40)")
    p.add_argument("--gait", help="base preset for the other parameters (default: the config's gait, or jogging "
                   "without --config)")
    add_plant_options(p)
    p.add_argument("--threads", type=THREADS,
                   help=f"worker threads, {THREADS_HELP} (default: the CPUs this process may use)")
    p.add_argument("--out", type=out_file, help="JSON result file (default atlas_<gait>.json); resumed if it matches")
    p.add_argument("--plot", type=out_dir, metavar="DIR", help="write the heat map PNG into DIR")
    p.add_argument("--ray", nargs="?", const="", metavar="ADDRESS",
                   help="rows as Ray tasks on the cluster at ADDRESS (default: a local Ray); pays only on a "
                   "cluster with more cores than this machine: on one machine the thread pool is faster, and for "
                   "small grids always (Ray's start-up costs seconds); needs the ray extra")
    p.set_defaults(run=main)


def pitching_summary(r: dict) -> str:
    """The pitching atlas's extra lines: what its body is, how its cells without a stable gait failed, and the
    pitch amplitude and |eigenvalue| ranges of its gaits."""
    from collections import Counter

    b, cells = r["body"], r["cells"]
    lines = [f"pitching body: I = {b['inertia']} kg m^2, d = {b['hip_spacing']} m, L = {b['length']} m"
             f"{', pitch locked' if b['lock_pitch'] else ''}; cells are period-1 gaits of the pitching stride map"]
    unstable = sum(c["periodic"] and not c["stable"] and c["failure"] is None for c in cells)
    fails = Counter(c["failure"] for c in cells if c["failure"] is not None)
    parts = [f"{unstable} unstable"] + [f"{n} {k}" for k, n in sorted(fails.items())]
    lines.append("not stable: " + ", ".join(parts))
    amp = [c["pitch_amplitude"] for c in cells if c["periodic"]]
    if amp:
        lines.append(f"pitch amplitude of the gaits found: {min(amp):.4f}..{max(amp):.4f} rad")
    point = sum(c["point_period"] is not None for c in cells)
    point1 = sum(c["point_period"] == 1 for c in cells)
    point_stable = sum(c["point_stable"] for c in cells)
    point1_stable = sum(c["point_stable"] and c["point_period"] == 1 for c in cells)
    lines.append(f"point model at the same cells: {point} periodic ({point1} period 1), {point_stable} stable "
                 f"({point1_stable} period 1)")
    both = [c for c in cells if c["stable"] and c["point_stable"]]
    only = sum(c["stable"] and not c["point_stable"] for c in cells)
    lost_unstable = sum(c["point_stable"] and c["periodic"] and not c["stable"] for c in cells)
    lost_none = sum(c["point_stable"] and not c["periodic"] for c in cells)
    text = f"stable under both bodies: {len(both)}"
    if both:
        dv = [c["mean_speed"] - c["point_mean_speed"] for c in both]
        text += f" (pitching minus point speed {min(dv):+.3f}..{max(dv):+.3f} m/s)"
    lines.append(f"{text}; only under the pitching body: {only}; stable under the point model but under the "
                 f"pitching body unstable: {lost_unstable}, no gait found: {lost_none}")
    for name, key, flag in (("pitching", "mean_speed", "stable"), ("point", "point_mean_speed", "point_stable")):
        st = [c for c in cells if c[flag]]
        if st:
            f = max(st, key=lambda c: c[key])
            lines.append(f"fastest stable {name} gait: {f[key]:.3f} m/s at {r['x']['name']} = {f['x']:.4f}, "
                         f"{r['y']['name']} = {f['y']:.4f}")
    return "\n".join(lines)


def main(args) -> int:
    x, y = Axis.parse(args.x), Axis.parse(args.y)
    if args.config is None:
        args.gait = args.gait or "jogging"
    name = args.gait or pathlib.Path(args.config).stem
    out = args.out or f"atlas_{name}.json"
    if args.ray is not None:
        from rhex_gym.ray import atlas as atlas_ray

        r = atlas_ray.run(x, y, args.gait, args.lo_rule, args.config, out, address=args.ray or None)
    else:
        r = analysis.atlas(x, y, args.gait, args.lo_rule, args.config, args.threads, out)
    cells = r["cells"]
    found = sum(c["periodic"] for c in cells)
    stable = sum(c["stable"] for c in cells)
    print(f"{len(cells)} cells in {r['seconds']:.1f} s: {found} periodic, {stable} stable; wrote {out}")
    if r.get("body_model") == "pitching":
        print(pitching_summary(r))
    if args.plot:
        from rhex_gym import plots

        print(f"wrote {plots.atlas_heatmap(r, pathlib.Path(args.plot) / f'atlas_{name}.png')}")
    return 0
