"""Result files are written atomically: a temp file in the same folder, fsync, then rename."""

from __future__ import annotations

import json
import os
import pathlib
import tempfile
from typing import Any


def write_atomic(path: str | os.PathLike, data: bytes | str) -> pathlib.Path:
    """Writes ``data`` to ``path`` so that a reader (or a crash) never sees a partial file."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise
    return path


def write_json(path: str | os.PathLike, obj: Any) -> pathlib.Path:
    return write_atomic(path, json.dumps(obj, indent=2, allow_nan=False, default=_plain))


def _plain(o: Any) -> Any:
    """numpy scalars and arrays to plain Python for json."""
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
