"""The sweep's learning curves (``curves.png``)."""

from __future__ import annotations

import math
import pathlib
from typing import Any


def plot_curves(curves: dict[str, dict[str, Any]], out: pathlib.Path) -> pathlib.Path:
    """One panel per trial: mean episode return (VecMonitor, last 100 episodes) against timesteps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rhex_gym.plots import _save

    names = sorted(curves, key=lambda k: curves[k]["label"])
    cols = min(4, len(names))
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False, sharey=True,
                             constrained_layout=True)
    for ax in axes.flat[len(names):]:
        ax.axis("off")
    for ax, name in zip(axes.flat, names):
        c = curves[name]
        ys = [math.nan if y is None else y for y in c["mean_episode_return"]]
        ax.plot(c["num_timesteps"], ys, "o-", ms=3)
        ax.set_title(c["label"], fontsize=8)
        ax.set_xlabel("timesteps (strides)", fontsize=8)
        ax.grid(alpha=0.3)
    for ax in axes[:, 0]:
        ax.set_ylabel("mean episode return", fontsize=8)
    return _save(fig, out)
