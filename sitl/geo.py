"""Local east/north metric frame anchored at a lon/lat origin (equirectangular, WGS-84 radius)."""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6378137.0


@dataclass(frozen=True)
class LonLat:
    """A geographic position in decimal degrees (WGS-84)."""

    lon: float
    lat: float

    def __post_init__(self) -> None:
        if not -180.0 <= self.lon <= 180.0:
            raise ValueError(f"Expected lon in [-180, 180] degrees, got {self.lon!r}.")
        if not -90.0 <= self.lat <= 90.0:
            raise ValueError(f"Expected lat in [-90, 90] degrees, got {self.lat!r}.")


@dataclass(frozen=True)
class LocalFrame:
    """Flat-earth projection around ``origin``; accurate to centimetres over a few kilometres.

    Parameters
    ----------
    origin
        The point that maps to east = north = 0 metres.
    """

    origin: LonLat

    def to_local(self, lon: float, lat: float) -> tuple[float, float]:
        """Return (east, north) in metres of ``lon``/``lat`` degrees."""
        north = math.radians(lat - self.origin.lat) * EARTH_RADIUS_M
        east = math.radians(lon - self.origin.lon) * EARTH_RADIUS_M * math.cos(math.radians(self.origin.lat))
        return east, north

    def to_lonlat(self, east: float, north: float) -> tuple[float, float]:
        """Return (lon, lat) in degrees of a point ``east``/``north`` metres from the origin."""
        lat = self.origin.lat + math.degrees(north / EARTH_RADIUS_M)
        lon = self.origin.lon + math.degrees(
            east / (EARTH_RADIUS_M * math.cos(math.radians(self.origin.lat)))
        )
        return lon, lat


def parse_lonlat(text: str) -> LonLat:
    """Parse ``"LON,LAT"`` in decimal degrees.

    Raises
    ------
    ValueError
        If the text is not two comma-separated numbers in range.
    """
    parts = text.split(",")
    if len(parts) != 2:
        raise ValueError(f"Expected LON,LAT in decimal degrees, got {text!r}.")
    try:
        lon, lat = float(parts[0]), float(parts[1])
    except ValueError:
        raise ValueError(f"Expected LON,LAT in decimal degrees, got {text!r}.") from None
    return LonLat(lon, lat)
