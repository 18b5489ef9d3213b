"""The core's schema (``src/schema.rs``, ``_rhex.schema_json()``): every name the Python fronts use, with
its default, allowed range or choices, unit and one-line doc, read once from the core.

Sections: ``task`` (the env's task kwargs, each with its ``path`` in the core's task dict), ``domain``
(the keys of ``set_domain``), ``action`` (the six clock fields), ``lo_rules``, ``observation``,
``rewards`` and ``diagnostics``. The fronts build their name lists from it (``TASK_KWARGS``, the reset
options, the training config's sections, the CLI's ranges), and tests/test_schema.py holds the env's
docstring tables and the remaining hand-written lists to it.
"""

from __future__ import annotations

import json
from typing import Any

from rhex_gym._rhex import schema_json

#: The whole schema, as the core exports it.
SCHEMA: dict[str, Any] = json.loads(schema_json())


def fields(section: str) -> list[dict[str, Any]]:
    """The entries of one section, in the core's order."""
    return SCHEMA[section]


def names(section: str) -> tuple[str, ...]:
    """The names of one section, in the core's order."""
    return tuple(f["name"] for f in SCHEMA[section])


def field(section: str, name: str) -> dict[str, Any]:
    """One entry by name (``KeyError`` naming the section if there is none)."""
    for f in SCHEMA[section]:
        if f["name"] == name:
            return f
    raise KeyError(f"{section} has no entry {name!r}; it has {', '.join(names(section))}")


def closed_range(section: str, name: str) -> tuple[float, float]:
    """``(lo, hi)`` of an entry's allowed range."""
    r = field(section, name)["range"]
    return (r["lo"], r["hi"])


def task_kwargs(prefix: str = "") -> tuple[str, ...]:
    """The env's task kwargs (the entries with a kwarg; ``max_strides`` has none), optionally only
    those whose core path starts with ``prefix`` (``"perturbation."``, ``"domain.terrain_"``)."""
    return tuple(f["name"] for f in SCHEMA["task"] if f["kwarg"] and f["path"].startswith(prefix))
