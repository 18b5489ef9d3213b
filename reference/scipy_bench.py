"""The SciPy side of ``rhex-gym bench``: the RHex-SLIP model as a researcher would write it without
rhex-gym (``scipy_model.py``: ``solve_ivp`` with terminal events, one call per continuous mode and clock
segment), timed and measured for accuracy so that it is compared with the Rust core at matched accuracy.

Not part of the package: ``rhex-gym perf`` loads this file by path when it finds ``reference/``.
``python reference/scipy_bench.py`` prints the SciPy accuracy/speed table on its own.

Everything here measures one stride-map evaluation P(x): from a tripod-1 touchdown with section
coordinates x = (v, delta, tau) to the next one. The accuracy of a solver setting is
``max |P(x) - P_ref(x)|`` over the three coordinates, with P_ref a tight DOP853 run.
"""

from __future__ import annotations

import importlib.util
import math
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent

# Tight reference: DOP853 (8th order), far below every tolerance compared.
REF_METHOD, REF_RTOL, REF_ATOL = "DOP853", 1e-12, 1e-14
# atol = ATOL_FACTOR * rtol: the state is O(0.1-1) (m, m/s), so atol matters only near zero crossings.
ATOL_FACTOR = 1e-2
# RK45 is solve_ivp's default (what a researcher writes first); DOP853 is what scipy_model.py uses.
METHODS = ("DOP853", "RK45")
RTOLS_FULL = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11)
RTOLS_QUICK = (1e-6, 1e-8, 1e-10)


def load_model(path: str | pathlib.Path | None = None):
    """``scipy_model.py`` (beside this file by default) as a module."""
    p = pathlib.Path(path) if path is not None else HERE / "scipy_model.py"
    spec = importlib.util.spec_from_file_location("rhex_scipy_model", p)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot load {p}")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class ScipyBench:
    """Stride-map evaluations of the SciPy model for one gait, with a chosen solve_ivp method."""

    def __init__(self, gait: str = "jogging", model=None):
        self.sm = model if model is not None else load_model()
        self.gait = gait

    def map(self, x, method: str, rtol: float, atol: float | None = None):
        """P(x) and the stride's counts (nfev = right-hand-side evaluations)."""
        atol = ATOL_FACTOR * rtol if atol is None else atol
        old = self.sm.METHOD
        self.sm.METHOD = method  # run_hybrid reads the module global at each call
        try:
            out, nxt, t0, counts = self.sm.section_map(self.gait, np.asarray(x, float), rtol=rtol, atol=atol, full=True)
        finally:
            self.sm.METHOD = old
        counts = {**counts, "stride_seconds": nxt["t"] - t0}
        return np.asarray(out, float), counts

    def reference(self, x):
        return self.map(x, REF_METHOD, REF_RTOL, REF_ATOL)[0]

    def time_map(self, x, method: str, rtol: float, repeats: int = 3, min_time: float = 0.05):
        """Best-of-``repeats`` wall time of one P(x) (each repeat runs the map until ``min_time``)."""
        best = math.inf
        nfev = 0
        for _ in range(max(1, repeats)):
            n, t0 = 0, time.perf_counter()
            while True:
                _, counts = self.map(x, method, rtol)
                n += 1
                dt = time.perf_counter() - t0
                if dt >= min_time:
                    break
            best = min(best, dt / n)
            nfev = counts["nfev"]
        return best, nfev

    def sweep(self, x, ref, rtols=RTOLS_FULL, methods=METHODS, repeats: int = 3, min_time: float = 0.05):
        """Accuracy and speed of each (method, rtol): a list of dicts."""
        rows = []
        for method in methods:
            for rtol in rtols:
                p, counts = self.map(x, method, rtol)
                sec, nfev = self.time_map(x, method, rtol, repeats, min_time)
                rows.append(
                    {
                        "method": method,
                        "rtol": rtol,
                        "atol": ATOL_FACTOR * rtol,
                        "map_error": float(np.max(np.abs(p - ref))),
                        "rhs_evals_per_stride": int(nfev),
                        "solve_ivp_calls_per_stride": int(counts["solve_ivp_calls"]),
                        "us_per_stride": sec * 1e6,
                        "strides_per_second": 1.0 / sec,
                        "sim_seconds_per_second": counts["stride_seconds"] / sec,
                        "ns_per_rhs_eval_all_in": sec / max(nfev, 1) * 1e9,
                    }
                )
        return rows

    def fixed_point(self, x0, rtol: float = 1e-10, atol: float = 1e-12, tol: float = 1e-11, max_iter: int = 8):
        """Newton on P(x) - x from ``x0`` (DOP853, forward-difference Jacobian). Returns (x, residual)."""
        old = self.sm.METHOD
        self.sm.METHOD = "DOP853"
        try:
            x = np.asarray(x0, float)
            res = math.inf
            for _ in range(max_iter):
                px = self.sm.section_map(self.gait, x, rtol=rtol, atol=atol)
                r = px - x
                res = float(np.max(np.abs(r)))
                if res <= tol:
                    break
                jac = self.sm._fd_jacobian(self.gait, x, px, "vertical_force", rtol, atol)
                x = x - np.linalg.solve(jac - np.eye(len(x)), r)
            return x, res
        finally:
            self.sm.METHOD = old


def matched(rows, target_error: float):
    """Per method: the loosest tolerance of the sweep at least as accurate as ``target_error``, and the
    time per stride at exactly that error interpolated log-log between the two bracketing tolerances."""
    out = {}
    for method in sorted({r["method"] for r in rows}):
        rs = sorted((r for r in rows if r["method"] == method), key=lambda r: -r["rtol"])  # loose first
        ok = [r for r in rs if r["map_error"] <= target_error]
        if not ok:
            out[method] = None
            continue
        pick = ok[0]
        interp = pick["us_per_stride"]
        looser = [r for r in rs if r["rtol"] > pick["rtol"] and r["map_error"] > target_error]
        if looser:
            lo = looser[-1]  # the next looser tolerance, less accurate than the target
            e0, e1 = math.log(lo["map_error"]), math.log(max(pick["map_error"], 1e-300))
            t0, t1 = math.log(lo["us_per_stride"]), math.log(pick["us_per_stride"])
            if e0 != e1:
                w = (math.log(target_error) - e0) / (e1 - e0)
                interp = math.exp(t0 + min(max(w, 0.0), 1.0) * (t1 - t0))
        out[method] = {**pick, "us_per_stride_interpolated": interp}
    return out


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    sb = ScipyBench()
    x, res = sb.fixed_point([1.0734036, -0.7474618, -0.0247331])
    print(f"jogging fixed point (DOP853 rtol 1e-10): {x}  residual {res:.1e}")
    ref = sb.reference(x)
    rows = sb.sweep(x, ref, RTOLS_QUICK if quick else RTOLS_FULL, repeats=2 if quick else 3)
    print(f"{'method':<8}{'rtol':>8}{'map error':>12}{'RHS/stride':>12}{'calls':>7}{'us/stride':>11}{'us/RHS':>9}")
    for r in rows:
        print(
            f"{r['method']:<8}{r['rtol']:>8.0e}{r['map_error']:>12.2e}{r['rhs_evals_per_stride']:>12}"
            f"{r['solve_ivp_calls_per_stride']:>7}{r['us_per_stride']:>11.0f}{r['ns_per_rhs_eval_all_in'] / 1e3:>9.1f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
