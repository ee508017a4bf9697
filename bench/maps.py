"""Generated benchmark maps, deterministic per seed, written as GeoJSON in WGS84 lon/lat.

- ``islands``: a random star-shaped lake about 900 m across with 3 random islands (shapely).
- ``peninsula``: an 800 m × 500 m rectangle with a 40 m wide peninsula reaching 75 % across it.
- ``open_water``: a square survey area inside a larger navigable box (open water, no shore), for
  the scaling runs.

Coordinates are built in metres around a fixed origin and mapped to lon/lat with a local
equirectangular projection (good to centimetres at these sizes).
Usage: ``python -m bench.maps [--seed 0] [--out bench/out/maps]``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
from shapely.affinity import rotate
from shapely.geometry import Point, Polygon, box, mapping
from shapely.geometry.polygon import orient

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench/out/maps"
ORIGIN = (10.0, 50.0)  # lon, lat of the local frame's origin (open country, central Europe)
_M_PER_DEG = 111_320.0


def to_lonlat(poly: Polygon) -> Polygon:
    lon0, lat0 = ORIGIN
    kx = 1.0 / (_M_PER_DEG * math.cos(math.radians(lat0)))
    ky = 1.0 / _M_PER_DEG

    def ring(coords: Any) -> list[tuple[float, float]]:
        return [(round(lon0 + x * kx, 9), round(lat0 + y * ky, 9)) for x, y in coords]

    return orient(Polygon(ring(poly.exterior.coords), [ring(i.coords) for i in poly.interiors]), 1.0)


def _blob(rng: np.random.Generator, cx: float, cy: float, radius: float, n: int, rough: float) -> Polygon:
    """A star-shaped polygon: radius times a smooth random factor (a few low Fourier modes)."""
    t = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    f = np.ones(n)
    for m in range(2, 6):
        f += rough / m * rng.normal() * np.cos(m * t + rng.uniform(0, 2 * math.pi))
    f = np.clip(f, 0.55, 1.6)
    return Polygon(np.c_[cx + radius * f * np.cos(t), cy + radius * f * np.sin(t)]).buffer(0)


def islands(seed: int = 0, n_islands: int = 3) -> Polygon:
    """A random lake about 900 m across with ``n_islands`` disjoint random islands, in metres."""
    rng = np.random.default_rng(seed)
    lake = _blob(rng, 0.0, 0.0, 450.0, 160, 0.35)
    inner = lake.buffer(-90.0)  # islands keep 90 m from the shore
    holes: list[Polygon] = []
    minx, miny, maxx, maxy = inner.bounds
    while len(holes) < n_islands:
        c = Point(rng.uniform(minx, maxx), rng.uniform(miny, maxy))
        isl = _blob(rng, c.x, c.y, rng.uniform(25.0, 60.0), 40, 0.3)
        if inner.contains(isl) and all(isl.distance(h) > 60.0 for h in holes):
            holes.append(isl)
    return Polygon(lake.exterior.coords, [h.exterior.coords for h in holes])


def peninsula(seed: int = 0) -> Polygon:
    """An 800 m × 500 m rectangle with a long thin peninsula from its south shore, in metres."""
    rng = np.random.default_rng(seed)
    rect = box(0.0, 0.0, 800.0, 500.0)
    x = rng.uniform(300.0, 500.0)
    tilt = rng.uniform(-10.0, 10.0)
    spit = rotate(box(x - 10.0, -50.0, x + 10.0, 0.75 * 500.0 - 10.0), tilt, origin=(x, 0.0)).buffer(10.0)
    return orient(rect.difference(spit).buffer(0), 1.0)


def open_water(side_m: float = 10_000.0, margin_m: float = 500.0) -> tuple[Polygon, Polygon]:
    """(survey area, navigable box): a square ``side_m`` wide inside open water ``margin_m`` beyond it."""
    h = side_m / 2
    return box(-h, -h, h, h), box(-h - margin_m, -h - margin_m, h + margin_m, h + margin_m)


def write(poly: Polygon, path: Path, name: str, **props: Any) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    feat = {
        "type": "Feature",
        "properties": {"name": name, "source": "bench/maps.py (generated)", **props},
        "geometry": mapping(to_lonlat(poly)),
    }
    path.write_text(json.dumps({"type": "FeatureCollection", "features": [feat]}), encoding="utf-8")
    return path


def islands_file(seed: int = 0, out: Path = OUT) -> Path:
    return write(islands(seed), out / f"gen_islands_s{seed}.geojson", "random lake, 3 islands", seed=seed)


def peninsula_file(seed: int = 0, out: Path = OUT) -> Path:
    return write(
        peninsula(seed), out / f"gen_peninsula_s{seed}.geojson", "rectangle with a peninsula", seed=seed
    )


def open_water_files(side_m: float = 10_000.0, out: Path = OUT) -> tuple[Path, Path]:
    area, nav = open_water(side_m)
    return (
        write(area, out / f"gen_open_{side_m:.0f}m.geojson", "open-water square"),
        write(nav, out / f"gen_open_{side_m:.0f}m_nav.geojson", "navigable box"),
    )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(OUT))
    args = ap.parse_args()
    out = Path(args.out)
    for p in (islands_file(args.seed, out), peninsula_file(args.seed, out), *open_water_files(out=out)):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
