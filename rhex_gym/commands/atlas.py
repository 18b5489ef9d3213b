"""``rhex-gym atlas``: a grid over two gait parameters mapping existence and stability of gaits.

Rows are computed in parallel in the Rust core; with ``--out`` every finished row is written to the
file at once (atomically), and a run started again with the same ``--out`` and axes resumes after
the last finished row instead of starting over.
"""

from __future__ import annotations

import json
import pathlib
import time

from tqdm import tqdm

from rhex_gym.analysis import Axis, atlas_row
from rhex_gym.commands import add_plant_options
from rhex_gym.io import write_json

HELP = "sweep two gait parameters and map stable periodic gaits (period, speed, |eigenvalue|)"


def add_parser(sub) -> None:
    p = sub.add_parser("atlas", help=HELP, description=HELP)
    p.add_argument("--x", default="t_c:0.3:1.0:40", help="x axis name:lo:hi:n (default t_c:0.3:1.0:40)")
    p.add_argument("--y", default="phi_s:0.3:1.2:40", help="y axis name:lo:hi:n (default phi_s:0.3:1.2:40)")
    p.add_argument("--gait", help="base preset for the other parameters (default: the config's gait, or jogging "
                   "without --config)")
    add_plant_options(p)
    p.add_argument("--threads", type=int, help="worker threads (default: all cores)")
    p.add_argument("--out", help="JSON result file (default atlas_<gait>.json); resumed if it matches")
    p.add_argument("--plot", metavar="DIR", help="write the heat map PNG into DIR")
    p.set_defaults(run=main)


def run(x: Axis, y: Axis, gait=None, lo_rule=None, config=None, threads=None, out=None, progress=True) -> dict:
    """Computes (or resumes) the atlas; returns the result dict written to ``out``."""
    result = {"gait": gait or "as configured", "lo_rule": lo_rule or "as configured", "config": config,
              "x": {"name": x.name, "values": x.values().tolist()},
              "y": {"name": y.name, "values": y.values().tolist()}, "axes": [x.spec(), y.spec()],
              "cells": [], "rows_done": 0, "seconds": 0.0}
    path = pathlib.Path(out) if out else None
    if path and path.exists():
        old = json.loads(path.read_text())
        same = all(old.get(k) == result[k] for k in ("axes", "gait", "lo_rule", "config"))
        if same:
            result = old
    t0 = time.perf_counter() - result["seconds"]
    rows = range(result["rows_done"], y.n)
    for j in tqdm(rows, total=y.n, initial=result["rows_done"], desc="atlas rows", disable=not progress):
        cells = atlas_row(x, y, j, gait, lo_rule, config, threads)
        for i, c in enumerate(cells):
            result["cells"].append({**c, "i": i, "j": j})
        result["rows_done"] = j + 1
        result["seconds"] = time.perf_counter() - t0
        if path:
            write_json(path, result)
    return result


def main(args) -> int:
    x, y = Axis.parse(args.x), Axis.parse(args.y)
    if args.config is None:
        args.gait = args.gait or "jogging"
    name = args.gait or pathlib.Path(args.config).stem
    out = args.out or f"atlas_{name}.json"
    r = run(x, y, args.gait, args.lo_rule, args.config, args.threads, out)
    cells = r["cells"]
    found = sum(c["periodic"] for c in cells)
    stable = sum(c["stable"] for c in cells)
    print(f"{len(cells)} cells in {r['seconds']:.1f} s: {found} periodic, {stable} stable; wrote {out}")
    if args.plot:
        from rhex_gym import plots

        print(f"wrote {plots.atlas_heatmap(r, pathlib.Path(args.plot) / f'atlas_{name}.png')}")
    return 0
