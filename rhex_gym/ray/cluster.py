"""Connecting to Ray: join a running cluster, or start a local one sized to this process's CPUs.

Two traps are handled here. Ray puts the driver's current directory on every worker's ``sys.path``:
started from a checkout of this repository, workers would import the source folder ``rhex_gym/``
(which has no compiled core) instead of the installed package, so ``ray.init`` runs from a neutral
directory. And a local Ray is kept on loopback (127.0.0.1): nothing it opens is meant for other hosts.
Ray on Linux would put it on the host's network address (it even rewrites an explicit ``127.0.0.1``);
its switch for single-machine Ray (what it does on macOS and Windows) keeps it on 127.0.0.1.
"""

from __future__ import annotations

import contextlib
import os
import tempfile

LOCAL_ONLY = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"  # "0": a Ray that no other node may join, on 127.0.0.1


@contextlib.contextmanager
def _neutral_cwd():
    old = os.getcwd()
    os.chdir(tempfile.gettempdir())
    try:
        yield
    finally:
        os.chdir(old)


def connect(address: str | None = None, cpus: int | None = None, runtime_env: dict | None = None) -> None:
    """Joins the cluster at ``address`` (``HOST:PORT``), or starts a local Ray with ``cpus`` CPUs (default:
    those this process may use). A no-op if this process is already connected."""
    import ray

    if ray.is_initialized():
        return
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    with _neutral_cwd():
        if address:
            ray.init(address=address, log_to_driver=False, runtime_env=runtime_env)
            return
        # Single-machine Ray: read by the processes ray.init starts, and (already imported) by this one.
        os.environ[LOCAL_ONLY] = "0"
        from ray._private import ray_constants

        ray_constants.ENABLE_RAY_CLUSTER = False
        n = cpus or len(os.sched_getaffinity(0))
        ray.init(num_cpus=n, include_dashboard=False, log_to_driver=False, runtime_env=runtime_env)
