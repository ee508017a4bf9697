"""Durable agent state: the running assignment and its progress, versioned and written atomically.

``state.json`` in the state directory holds a ``StateV2`` (a ``StateV1`` plus the drift replans). Writes go to a temp file that is fsynced,
``os.replace``d over the old file, and the directory is fsynced, so a kill -9 or power cut leaves
either the old or the new state, never half of one; a torn temp file is ignored (and removed) on load.

Versions: each file carries ``schema``. Older files are migrated forward one step at a time through
``MIGRATIONS``; a file from a newer agent is refused with ``StateError`` (downgrading would lose data).
Version 0 is the unversioned prototype format (``done`` instead of ``passes_done``, no hash); version 2
adds ``replans``, ``remaining_passes`` and ``passes_before`` (an on-board replan after drift).
"""

from __future__ import annotations

import json
import logging
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

from .exceptions import StateError

log = logging.getLogger(__name__)

SCHEMA = 2
FILE_NAME = "state.json"


@dataclass(frozen=True)
class StateV1:
    """What the agent must remember across restarts.

    Attributes
    ----------
    assignment
        The running assignment as its JSON text (``common.assignment.encode``), or None.
    version
        Its version (-1 when none).
    passes_done
        Passes completed, in sailing order.
    turning_radius_m
        Turning radius the mission was built for, metres.
    mission_hash
        ``mission_items.mission_hash`` of the mission last sent to the autopilot ("" if none); written
        *before* the upload, so a match after a restart proves the upload completed.
    chunk_first
        Waypoint index held at seq 2 of that mission (chunked and resumed missions start later).
    finished
        The assignment was sailed to the end.
    """

    schema: int = 1
    assignment: str | None = None
    version: int = -1
    passes_done: int = 0
    turning_radius_m: float = 0.0
    mission_hash: str = ""
    chunk_first: int = 0
    finished: bool = False


@dataclass(frozen=True)
class StateV2(StateV1):
    """``StateV1`` plus the on-board replans (``assignment`` is then the derived assignment: same
    version, the new radius in ``turning_radius_m``, the route from the replan pose).

    Attributes
    ----------
    replans
        On-board replans of this version so far.
    remaining_passes
        Pass ids the last replan left to sail, in their new order (empty before any replan).
    passes_before
        Passes completed before the last replan (``passes_done`` counts from 0 again after it).
    """

    schema: int = SCHEMA
    replans: int = 0
    remaining_passes: tuple[int, ...] = ()
    passes_before: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "remaining_passes", tuple(int(i) for i in self.remaining_passes))


def _v0_to_v1(doc: dict[str, Any]) -> dict[str, Any]:
    out = {k: v for k, v in doc.items() if k != "done"}
    out["passes_done"] = int(doc.get("done", 0))
    out.setdefault("mission_hash", "")
    out["schema"] = 1
    return out


# schema N -> function returning the schema N+1 document
def _v1_to_v2(doc: dict[str, Any]) -> dict[str, Any]:
    return {**doc, "schema": 2, "replans": 0, "remaining_passes": [], "passes_before": 0}


MIGRATIONS: dict[int, Callable[[dict[str, Any]], dict[str, Any]]] = {0: _v0_to_v1, 1: _v1_to_v2}


def migrate(doc: dict[str, Any]) -> StateV2:
    """Return the current state from a decoded document of any known schema.

    Raises
    ------
    StateError
        The schema is newer than this agent, unknown, or the fields do not fit.
    """
    schema = doc.get("schema", 0)
    if not isinstance(schema, int) or schema < 0:
        raise StateError(f"State schema must be an integer >= 0, got {schema!r}.")
    if schema > SCHEMA:
        raise StateError(
            f"State file has schema {schema}, newer than this agent understands ({SCHEMA}); "
            "upgrade the agent or move the file away."
        )
    while schema < SCHEMA:
        if schema not in MIGRATIONS:
            raise StateError(f"No migration from state schema {schema}.")
        doc = MIGRATIONS[schema](doc)
        schema = doc["schema"]
    known = {f.name for f in fields(StateV2)}
    unknown = set(doc) - known
    if unknown:
        raise StateError(f"Unknown state fields {sorted(unknown)}.")
    try:
        return StateV2(**doc)
    except TypeError as error:
        raise StateError(f"Bad state fields: {error}") from error


def load(state_dir: Path) -> StateV2 | None:
    """Return the saved state, or None when there is none; a leftover temp file is removed.

    Raises
    ------
    StateError
        The file is not JSON, or ``migrate`` refuses it.
    """
    path = Path(state_dir) / FILE_NAME
    tmp = path.with_name(path.name + ".tmp")
    if tmp.exists():
        log.warning("removing torn temp state %s (a write was interrupted)", tmp)
        tmp.unlink(missing_ok=True)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as error:
        raise StateError(f"State file {path} is not valid JSON: {error}") from error
    if not isinstance(doc, dict):
        raise StateError(f"State file {path} does not hold a JSON object.")
    return migrate(doc)


def save(state_dir: Path, state: StateV2) -> None:
    """Write ``state`` atomically: temp file, fsync, ``os.replace``, fsync of the directory."""
    directory = Path(state_dir)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / FILE_NAME
    tmp = path.with_name(path.name + ".tmp")
    data = json.dumps(asdict(state), sort_keys=True).encode("utf-8")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o640)
    try:
        os.write(fd, data)
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    dfd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(dfd)
    finally:
        os.close(dfd)
