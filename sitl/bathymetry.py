"""Water depth as a function of position east/north of the bathymetry origin."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from .exceptions import BathymetryError

MIN_DEPTH_M = 0.5


class Bathymetry(Protocol):
    """Anything that gives the water depth, in metres, at (east, north) metres from the origin."""

    def depth(self, east_m: float, north_m: float) -> float: ...


@dataclass(frozen=True)
class DefaultBathymetry:
    """``6 + 3 sin(e/40) cos(n/55) + 0.01 e`` metres, floored at 0.5 m (the issue's test lake)."""

    def depth(self, east_m: float, north_m: float) -> float:
        """Return the depth in metres at ``east_m``, ``north_m`` from the origin."""
        d = 6.0 + 3.0 * math.sin(east_m / 40.0) * math.cos(north_m / 55.0) + 0.01 * east_m
        return max(MIN_DEPTH_M, d)


@dataclass(frozen=True)
class ConstantBathymetry:
    """The same depth everywhere, in metres."""

    depth_m: float

    def depth(self, east_m: float, north_m: float) -> float:
        """Return the constant depth in metres."""
        return self.depth_m


@dataclass(frozen=True)
class GridBathymetry:
    """Bilinear interpolation in a regular grid, clamped at its edges.

    Attributes
    ----------
    east_m, north_m
        Increasing 1-D grid coordinates in metres from the origin.
    depth_m
        Depths in metres, shape ``(len(north_m), len(east_m))``.
    """

    east_m: NDArray[np.float64]
    north_m: NDArray[np.float64]
    depth_m: NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.depth_m.shape != (len(self.north_m), len(self.east_m)):
            raise BathymetryError(
                f"Expected depth of shape (len(north), len(east)) = ({len(self.north_m)}, {len(self.east_m)}),"
                f" got {self.depth_m.shape}."
            )
        if len(self.east_m) < 2 or len(self.north_m) < 2:
            raise BathymetryError("Expected a bathymetry grid of at least 2 x 2 points.")
        if np.any(np.diff(self.east_m) <= 0) or np.any(np.diff(self.north_m) <= 0):
            raise BathymetryError("Expected strictly increasing east and north grid coordinates.")

    def depth(self, east_m: float, north_m: float) -> float:
        """Return the interpolated depth in metres, floored at 0.5 m."""
        e = float(np.clip(east_m, self.east_m[0], self.east_m[-1]))
        n = float(np.clip(north_m, self.north_m[0], self.north_m[-1]))
        i = int(np.clip(np.searchsorted(self.east_m, e) - 1, 0, len(self.east_m) - 2))
        j = int(np.clip(np.searchsorted(self.north_m, n) - 1, 0, len(self.north_m) - 2))
        te = (e - self.east_m[i]) / (self.east_m[i + 1] - self.east_m[i])
        tn = (n - self.north_m[j]) / (self.north_m[j + 1] - self.north_m[j])
        d = self.depth_m
        value = (
            d[j, i] * (1 - te) * (1 - tn)
            + d[j, i + 1] * te * (1 - tn)
            + d[j + 1, i] * (1 - te) * tn
            + d[j + 1, i + 1] * te * tn
        )
        return max(MIN_DEPTH_M, float(value))


def parse_bathymetry(text: str) -> Bathymetry:
    """Build a bathymetry from ``default``, ``const:DEPTH_M`` or a path to an ``.npz`` grid.

    The ``.npz`` file holds arrays ``east`` and ``north`` (metres) and ``depth`` (metres, shape
    ``(len(north), len(east))``).

    Raises
    ------
    BathymetryError
        If the text is none of these, or the grid file is missing or malformed.
    """
    if text == "default":
        return DefaultBathymetry()
    if text.startswith("const:"):
        try:
            value = float(text[len("const:") :])
        except ValueError:
            raise BathymetryError(f"Expected const:DEPTH_M with a number, got {text!r}.") from None
        if not (math.isfinite(value) and value >= MIN_DEPTH_M):
            raise BathymetryError(f"Expected a constant depth >= {MIN_DEPTH_M} m, got {value!r}.")
        return ConstantBathymetry(value)
    path = Path(text)
    if path.suffix != ".npz":
        raise BathymetryError(f"Expected 'default', 'const:DEPTH_M' or a .npz grid file, got {text!r}.")
    try:
        with np.load(path) as data:
            return GridBathymetry(
                np.asarray(data["east"], dtype=float),
                np.asarray(data["north"], dtype=float),
                np.asarray(data["depth"], dtype=float),
            )
    except (OSError, KeyError, ValueError) as error:
        raise BathymetryError(f"Cannot read bathymetry grid {text!r}: {error}") from error
