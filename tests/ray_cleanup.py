"""Stops what a killed test run left of its loopback Ray clusters: every pid that tests/test_ray.py
recorded in /tmp/rr*/pids and that still runs Ray code, by its pid; then removes the folder.
`make test-ray` runs it after pytest, whatever pytest's outcome."""

import os
import pathlib
import shutil
import signal
import sys
import tempfile


def main() -> int:
    stopped = 0
    for pidfile in pathlib.Path(tempfile.gettempdir()).glob("rr*/pids"):
        for line in pidfile.read_text().split():
            pid = int(line)
            try:
                cmd = pathlib.Path(f"/proc/{pid}/cmdline").read_bytes().decode(errors="replace")
            except OSError:
                continue  # gone
            if "ray" in cmd:  # not a recycled pid
                try:
                    os.kill(pid, signal.SIGKILL)
                    stopped += 1
                except ProcessLookupError:
                    pass
        shutil.rmtree(pidfile.parent, ignore_errors=True)
    if stopped:
        print(f"ray_cleanup: stopped {stopped} leftover Ray processes", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
