"""The vehicle's "EEPROM": mission plans and parameters, saved atomically as versioned JSON."""

from __future__ import annotations

import json
import os
from dataclasses import asdict
from pathlib import Path
from typing import Any

from .exceptions import StateFileError
from .items import MissionItem

VERSION = 1


def save(path: Path, plans: dict[int, list[MissionItem]], params: dict[str, float]) -> None:
    """Write the state to ``path`` through a temporary file, fsync and rename (power-cut safe)."""
    document = {
        "version": VERSION,
        "plans": {str(t): [asdict(i) for i in items] for t, items in plans.items()},
        "params": params,
    }
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "w", encoding="utf-8") as handle:
        json.dump(document, handle)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)


def load(path: Path) -> tuple[dict[int, list[MissionItem]], dict[str, float]] | None:
    """Read the state saved by ``save``; None when the file does not exist.

    Raises
    ------
    StateFileError
        If the file is unreadable, malformed or written by a newer version.
    """
    if not path.exists():
        return None
    try:
        document: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
        version = int(document["version"])
        if version > VERSION:
            raise StateFileError(f"State file {path} has version {version}; this SITL reads up to {VERSION}.")
        plans = {int(t): [MissionItem(**i) for i in items] for t, items in document["plans"].items()}
        params = {str(k): float(v) for k, v in document["params"].items()}
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise StateFileError(f"Cannot read state file {path}: {error}") from error
    return plans, params
