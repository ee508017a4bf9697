"""Routes: the path one boat sails, as tagged segments (pass, turn, transit) in the local frame."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np

from .types import Pose


class SegmentKind(str, Enum):
    SWATH = "swath"  # on a pass, sonar data counts
    TURN = "turn"  # Dubins transition between passes
    TRANSIT = "transit"  # water-routed transition around land, or to/from the start


@dataclass(frozen=True)
class Segment:
    """A piece of a route: an (m, 2) polyline in metres; ``pass_id`` on SWATH segments."""

    kind: SegmentKind
    points: np.ndarray
    pass_id: int = -1

    @property
    def length_m(self) -> float:
        return float(np.hypot(*np.diff(self.points, axis=0).T).sum()) if len(self.points) > 1 else 0.0


@dataclass(frozen=True)
class Route:
    """One boat's closed route: start pose → passes in order → back to the start pose.

    ``visits`` lists ``(pass_id, reversed)`` in sailing order; ``length_m`` is the measured
    length of the concatenated segments.
    """

    boat: str
    start: Pose
    visits: tuple[tuple[int, bool], ...]
    segments: tuple[Segment, ...]

    @property
    def length_m(self) -> float:
        return float(sum(s.length_m for s in self.segments))

    def polyline(self) -> np.ndarray:
        """All segments joined, without repeating shared end points: (m, 2) metres."""
        parts = [self.segments[0].points] if self.segments else [np.array([[self.start.x, self.start.y]])]
        for seg in self.segments[1:]:
            pts = seg.points
            if len(parts[-1]) and np.allclose(parts[-1][-1], pts[0], atol=1e-6):
                pts = pts[1:]
            parts.append(pts)
        return np.concatenate(parts) if parts else np.zeros((0, 2))
