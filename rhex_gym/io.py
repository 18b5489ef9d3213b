"""Files in and out. Result files are written atomically: a temp file in the same folder, fsync, then
rename. Files a user names (configs, run directories, resume files) are read with errors that name the
file: a missing, unreadable or undecodable file is a ``ConfigError``, never a traceback."""

from __future__ import annotations

import json
import os
import pathlib
import tempfile
from typing import Any


def read_text(path: str | os.PathLike) -> str:
    """The UTF-8 text of ``path``; a file that is missing, a directory, unreadable or not UTF-8 is a
    ``ConfigError`` naming it."""
    from rhex_gym import ConfigError

    p = pathlib.Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{p}: is a directory, not a file") from None
    except OSError as e:
        raise ConfigError(f"{p}: cannot be read: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{p}: not UTF-8 text (byte {e.start}: {e.reason})") from None


def read_json(path: str | os.PathLike) -> Any:
    """The JSON document in ``path`` (as :func:`read_text`; malformed JSON is a ``ConfigError`` naming the
    file and the place)."""
    from rhex_gym import ConfigError

    try:
        return json.loads(read_text(path))
    except json.JSONDecodeError as e:
        raise ConfigError(f"{path}: not valid JSON: {e}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid JSON: nested too deeply") from None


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
