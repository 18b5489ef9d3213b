"""Figures of the paper's Sec. 3 (Figs. 9-12) and the gait atlas, drawn with matplotlib (Agg)."""

from __future__ import annotations

import os
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from rhex_gym import analysis


def _save(fig, out: str | os.PathLike) -> pathlib.Path:
    path = pathlib.Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    os.replace(tmp, path)
    return path


def fig9(result: dict, out, config=None) -> pathlib.Path:
    """COM height z(t): steady state, and settling after the paper's combined perturbation."""
    x = result["fixed_point"]["values"]
    gait, rule = result["gait"], result["lo_rule"]
    g = None if gait == "config" else gait
    steady = analysis.trajectory(x, 3, g, rule, config)
    p = analysis.PAPER_PERTURBATION
    xp = [x[0] + p["speed"], x[1] + p["heading"], x[2] + p["phase"], *x[3:]]
    transient = analysis.trajectory(xp, 8, g, rule, config)
    fig, ax = plt.subplots(2, 1, figsize=(7, 5.5), sharey=True, constrained_layout=True)
    ax[0].plot(steady["t"] - steady["t"][0], steady["z"], "k-")
    ax[0].set_title(f"{gait} ({rule}): steady state")
    ax[1].plot(transient["t"] - transient["t"][0], transient["z"], "k-")
    ax[1].set_title("after +0.4 m/s, +0.4 rad, +0.04 s at touchdown")
    for a in ax:
        a.set_ylabel("z (m)")
        a.grid(alpha=0.3)
    ax[1].set_xlabel("t (s)")
    return _save(fig, out)


def fig10(results: list[dict], presets: list[dict], out) -> pathlib.Path:
    """Mean speed vs t_c: model, robot (Table 3) and the two naive theories of Sec. 3.1."""
    by = {p["name"]: p for p in presets}
    rows = [(by[r["gait"]], r) for r in results if r["gait"] in by]
    rows.sort(key=lambda pr: pr[0]["t_c"])
    tc = np.array([p["t_c"] for p, _ in rows])
    fig, ax = plt.subplots(figsize=(7, 4.5))
    model = np.array([r["mean_speed"] if r["periodic"] else np.nan for _, r in rows])
    ax.plot(tc, model, "o-.", mfc="white", color="C0", label="RHex-SLIP (this model)")
    ax.plot(tc, [p["robot_speed"] for p, _ in rows], "ko", label="RHex (Table 3)")
    grid = np.linspace(0.2, 1.0, 100)
    ax.plot(grid, analysis.naive_speed_clock(grid), "k--", lw=1, label="naive: 0.3 / t_c")
    geo = [analysis.naive_speed_geometry(p["t_c"], p["duty"], p["phi_s"]) for p, _ in rows]
    ax.plot(tc, geo, "s", color="C3", mfc="none", label="naive: 2 zeta0 sin(phi_s/2) / t_s")
    for (p, _), t, v in zip(rows, tc, model):
        ax.annotate(p["name"], (t, v), textcoords="offset points", xytext=(4, 6), fontsize=8)
    ax.set_xlabel("t_c (s)")
    ax.set_ylabel("mean forward speed (m/s)")
    ax.set_ylim(0, max(2.0, np.nanmax(model) * 1.1))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out)


def fig11(results: list[dict], out) -> pathlib.Path:
    """Eigenvalue magnitudes of the stride map per gait; dashed: the largest."""
    fig, ax = plt.subplots(figsize=(7, 4))
    names, maxima = [], []
    for i, r in enumerate(results):
        mags = r["eigenvalues_abs"]
        ax.plot([i] * len(mags), mags, "o", color="C0", mfc="none")
        names.append(f"{r['gait']}\n({len(mags)} eig.)")
        maxima.append(max(mags) if mags else np.nan)
    ax.plot(range(len(results)), maxima, "k--", lw=1)
    ax.axhline(1.0, color="C3", lw=0.8)
    ax.set_xticks(range(len(results)), names, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("|eigenvalue| of DP")
    ax.grid(alpha=0.3, which="both")
    return _save(fig, out)


def pitching_stride(trace: dict, out) -> pathlib.Path:
    """(a) The COM path of one pitching stride and of the point model's; (b) the body's pitch over it."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
    q = np.asarray(trace["pitching"])
    a.plot(q[:, 1], q[:, 2], color="C0", label=f"pitching body ({trace['pitching_start']})")
    if trace["point"]:
        p = np.asarray(trace["point"])
        a.plot(p[:, 1], p[:, 2], "--", color="C1", label="point model (periodic gait)")
    a.set_xlabel("y from the section (m)")
    a.set_ylabel("COM height z (m)")
    a.set_title(f"{trace['gait']}: one stride from tripod 1's touchdown", fontsize=9)
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
    b.plot(q[:, 0], np.degrees(q[:, 3]), color="C0")
    b.axhline(0.0, color="C1", ls="--", lw=1, label="point model (no pitch)")
    b.set_xlabel("t from the section (s)")
    b.set_ylabel("pitch theta (deg, nose up)")
    b.legend(fontsize=8)
    b.grid(alpha=0.3)
    return _save(fig, out)


def fig12(result: dict, segment: dict | None, out) -> pathlib.Path:
    """(a) Touchdown speed and height over the run; (b) a (y, z) segment of the gait."""
    fig, ax = plt.subplots(1, 2 if segment else 1, figsize=(11 if segment else 7, 4), squeeze=False)
    a = ax[0][0]
    n = np.arange(1, len(result["td_speed"]) + 1)
    a.plot(n, result["td_speed"], ".", ms=1.5, color="C0", label="speed v at TD (m/s)")
    a2 = a.twinx()
    a2.plot(n, result["td_height"], ".", ms=1.5, color="C1", label="height z at TD (m)")
    a.set_xlabel("stride")
    a.set_ylabel("v (m/s)", color="C0")
    a2.set_ylabel("z (m)", color="C1")
    lyap = result.get("lyapunov")
    extra = f", lambda_1 = {lyap:.3g}/stride" if lyap is not None else ""
    a.set_title(f"{result['kind']} ({result['distinct_states']} distinct TD states in the tail{extra})", fontsize=9)
    if segment:
        b = ax[0][1]
        b.plot(segment["y"] - segment["y"][0], segment["z"], "k-")
        b.set_xlabel("y (m)")
        b.set_ylabel("z (m)")
        b.set_aspect("equal", adjustable="datalim")
        b.set_title("a segment of the gait", fontsize=9)
    return _save(fig, out)


def atlas_heatmap(atlas: dict, out) -> pathlib.Path:
    """Existence/period, mean speed and largest |eigenvalue| over the two swept gait fields."""
    xs, ys = np.array(atlas["x"]["values"]), np.array(atlas["y"]["values"])
    shape = (len(ys), len(xs))
    period, speed, lam = np.full(shape, np.nan), np.full(shape, np.nan), np.full(shape, np.nan)
    for c in atlas["cells"]:
        i, j = c["j"], c["i"]
        if c["periodic"]:
            period[i, j] = c["period_strides"]
            speed[i, j] = c["mean_speed"]
            lam[i, j] = c["max_abs_eigenvalue"] if c["max_abs_eigenvalue"] is not None else np.nan
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ext = [xs[0], xs[-1], ys[0], ys[-1]]
    for a, data, title, cmap, vmax in [
        (axes[0], period, "period (strides); blank: none found", "tab20", None),
        (axes[1], speed, "mean speed (m/s)", "viridis", None),
        (axes[2], lam, "largest |eigenvalue| (clipped at 1.5; >1 unstable)", "magma", 1.5),
    ]:
        im = a.imshow(data, origin="lower", extent=ext, aspect="auto", cmap=cmap, interpolation="nearest", vmax=vmax)
        fig.colorbar(im, ax=a)
        a.set_xlabel(atlas["x"]["name"])
        a.set_ylabel(atlas["y"]["name"])
        a.set_title(title, fontsize=9)
    fig.suptitle(f"gait atlas around {atlas['gait']} ({atlas['lo_rule']})", fontsize=10)
    return _save(fig, out)


def terrain_recovery(report: dict, out) -> pathlib.Path:
    """Fig. 9's style for a step down: COM height z(t) and the ground under it after the step, per gait,
    and the touchdown state's distance to the periodic gait per stride."""
    rows = [g for g in report["gaits"] if g["recovery"]]
    fig, ax = plt.subplots(len(rows) + 1, 1, figsize=(7, 2.2 * (len(rows) + 1)), constrained_layout=True)
    step = report["recovery_step"]
    for a, g in zip(ax, rows):
        r = g["recovery"]
        a.plot(r["t"], r["z"], "k-", label="COM z")
        a.step(r["t"], r["ground"], "C3-", where="post", lw=1, label="ground under the COM")
        a.set_title(f"{g['gait']}: step of {100 * step:+.1f} cm ahead of the stance feet ({r['outcome']})", fontsize=9)
        a.set_ylabel("z (m)")
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7, loc="upper right")
    ax[len(rows) - 1].set_xlabel("t after the step's touchdown (s)")
    b = ax[-1]
    for g in rows:
        e = g["recovery"]["errors"]
        b.semilogy(np.arange(1, len(e) + 1), np.maximum(e, 1e-12), ".-", label=g["gait"])
    b.axhline(0.01, color="k", lw=0.8, ls="--")
    b.set_xlabel("stride after the step")
    b.set_ylabel("distance to the gait")
    b.legend(fontsize=7)
    b.grid(alpha=0.3, which="both")
    return _save(fig, out)
