"""``rhex-gym atlas --ray``: the atlas's rows as Ray tasks over a cluster (one row a task, one CPU each).

Same result file as the local atlas, written atomically as rows finish, so either can resume the other:
the file holds the finished rows in order (``rows_done``); a row that finishes before an earlier one waits
in memory until the rows before it are in (an interrupted run loses at most those).

Where it pays: a row of the default 40 x 40 grid is 1-3 s of Newton iterations, so a task's overhead
(milliseconds, plus a worker's start) is small against it; on one machine the local thread pool has
the same cores without Ray's start-up (several seconds), so ``--ray`` wins only when the cluster has
more cores than this machine. Measured numbers are in docs/SCALING.md."""

from __future__ import annotations

import pathlib
import time
from typing import Any

from tqdm import tqdm

from rhex_gym.analysis import Axis
from rhex_gym.io import write_json


def _row(xs: str, ys: str, j: int, gait, lo_rule, config_text: str | None) -> list[dict]:
    """One atlas row in a Ray worker (the plant config travels as text: a node has no copy of the file)."""
    import tempfile

    from rhex_gym.analysis import atlas_row

    x, y = Axis.parse(xs), Axis.parse(ys)
    if config_text is None:
        return atlas_row(x, y, j, gait, lo_rule, None, 1)
    with tempfile.NamedTemporaryFile("w", suffix=".toml") as f:
        f.write(config_text)
        f.flush()
        return atlas_row(x, y, j, gait, lo_rule, f.name, 1)


def run(x: Axis, y: Axis, gait="jogging", lo_rule=None, config=None, out=None, address: str | None = None,
        progress: bool = True) -> dict[str, Any]:
    """Computes (or resumes) the atlas on Ray; returns the result dict written to ``out``."""
    import ray

    from rhex_gym.analysis import atlas_start
    from rhex_gym.ray.cluster import connect

    result, path = atlas_start(x, y, gait, lo_rule, config, out)
    config_text = pathlib.Path(config).read_text() if config else None
    t0 = time.perf_counter() - result["seconds"]
    connect(address)
    task = ray.remote(num_cpus=1)(_row)
    pending = {task.remote(x.spec(), y.spec(), j, gait, lo_rule, config_text): j
               for j in range(result["rows_done"], y.n)}
    finished: dict[int, list[dict]] = {}
    bar = tqdm(total=y.n, initial=result["rows_done"], desc="atlas rows (ray)", disable=not progress)
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            j = pending.pop(done[0])
            finished[j] = ray.get(done[0])
            bar.update(1)
            while result["rows_done"] in finished:  # append the rows that are now in order
                k = result["rows_done"]
                result["cells"].extend({**c, "i": i, "j": k} for i, c in enumerate(finished.pop(k)))
                result["rows_done"] = k + 1
                result["seconds"] = time.perf_counter() - t0
                if path:
                    write_json(path, result)
    finally:
        bar.close()
        for ref in pending:
            ray.cancel(ref)
    return result
