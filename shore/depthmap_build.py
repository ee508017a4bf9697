"""Build the depth map and write its files (the work behind ``shore depthmap``).

Writes into the output folder: ``grid.csv`` (lon, lat, depth_m, std_m per cell centre inside the
area), ``grid.geojson`` and ``soundings.geojson`` (points, for QGIS), ``depth.png`` (depth with
contours, the boats' tracks and the lake outline), ``uncertainty.png`` (the map's standard
deviation), ``depthmap.json`` (hyperparameters and counts) and, where rasterio is installed,
``depth.tif`` (two bands, depth and std, in the survey's local azimuthal-equidistant frame). Depths
are metres below the surface.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from numpy.typing import NDArray
from shapely.geometry.base import BaseGeometry

from common.exceptions import InputError
from common.frame import LocalFrame
from common.geo import load_polygon

from .depthmap import GPParams, build_model, fit_hyperparameters, predict
from .soundings import Soundings, read_logs

NEAR_AREA_M = 50.0  # soundings farther outside the area than this are ignored


@dataclass(frozen=True)
class DepthGrid:
    """The map on a regular grid in the local frame (metres); NaN outside the area.

    Attributes
    ----------
    x, y
        Cell-centre coordinates, metres east/north, shapes (nx,) and (ny,).
    depth_m, std_m
        Depth below the surface and its standard deviation, metres, shape (ny, nx).
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    depth_m: NDArray[np.float64]
    std_m: NDArray[np.float64]


def map_grid(
    area_m: BaseGeometry, cell_m: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Cell centres covering the area's bounds and which of them lie inside the area."""
    minx, miny, maxx, maxy = area_m.bounds
    x = np.arange(minx + cell_m / 2, maxx, cell_m)
    y = np.arange(miny + cell_m / 2, maxy, cell_m)
    gx, gy = np.meshgrid(x, y)
    inside = shapely.contains_xy(area_m, gx, gy)
    return x, y, inside


def build_depthmap(
    logs: Path, area_path: Path, out: Path, cell_m: float = 5.0, seed: int = 0
) -> dict[str, Any]:
    """Read the logs, fit and predict the map, and write every output file; returns the summary.

    Raises
    ------
    LogError
        Missing logs folder, no sonar CSVs, or no valid rows.
    GeometryError
        The area file is missing, not GeoJSON or not a valid polygon.
    InputError
        No sounding lies in or near the area.
    """
    t0 = time.perf_counter()
    soundings = read_logs(logs)
    area = load_polygon(area_path)
    frame = LocalFrame.around(area)
    area_m: BaseGeometry = frame.to_local(area)
    xy = soundings.local_xy(frame)
    near = shapely.contains_xy(area_m.buffer(NEAR_AREA_M), xy[:, 0], xy[:, 1])
    if not near.any():
        raise InputError(
            f"none of the {len(soundings)} soundings lies within {NEAR_AREA_M:g} m of {area_path}."
        )
    soundings, xy = soundings.take(near), xy[near]
    params = fit_hyperparameters(xy, soundings.depth_m, seed=seed)
    model = build_model(xy, soundings.depth_m, params)
    x, y, inside = map_grid(area_m, cell_m)
    gx, gy = np.meshgrid(x, y)
    mean, std = predict(model, np.column_stack([gx[inside], gy[inside]]))
    depth = np.full(gx.shape, np.nan)
    sd = np.full(gx.shape, np.nan)
    depth[inside], sd[inside] = np.maximum(mean, 0.0), std
    grid = DepthGrid(x, y, depth, sd)
    build_s = time.perf_counter() - t0

    out.mkdir(parents=True, exist_ok=True)
    lon, lat = frame.to_lonlat_xy(gx[inside], gy[inside])
    _write_grid_csv(out / "grid.csv", lon, lat, depth[inside], sd[inside])
    _write_geojson(out / "grid.geojson", _grid_features(lon, lat, depth[inside], sd[inside]))
    _write_geojson(out / "soundings.geojson", _sounding_features(soundings))
    wrote_tif = _write_geotiff(out / "depth.tif", grid, frame, cell_m)
    from .depthmap_plot import plot_depth, plot_uncertainty

    plot_depth(out / "depth.png", grid, area_m, xy, soundings.boat)
    plot_uncertainty(out / "uncertainty.png", grid, area_m, xy, soundings.boat)
    summary = _summary(soundings, params, grid, cell_m, build_s, frame, wrote_tif)
    (out / "depthmap.json").write_text(
        json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8"
    )
    return summary


def _summary(
    s: Soundings,
    params: GPParams,
    grid: DepthGrid,
    cell_m: float,
    build_s: float,
    frame: LocalFrame,
    tif: bool,
) -> dict[str, Any]:
    boats, counts = np.unique(s.boat, return_counts=True)
    ok = np.isfinite(grid.depth_m)
    return {
        "soundings_used": len(s),
        "soundings_per_boat": {str(b): int(n) for b, n in zip(boats, counts)},
        "skipped_rows": dict(sorted(s.skipped.items())),
        "params": asdict(params),
        "cells": int(ok.sum()),
        "cell_m": cell_m,
        "depth_min_m": float(np.min(grid.depth_m[ok])),
        "depth_max_m": float(np.max(grid.depth_m[ok])),
        "std_median_m": float(np.median(grid.std_m[ok])),
        "frame_origin_lonlat": [frame.lon0, frame.lat0],
        "build_s": round(build_s, 3),
        "geotiff": tif,
    }


def _write_grid_csv(path: Path, lon: NDArray[np.float64], lat: NDArray[np.float64],
                    depth: NDArray[np.float64], std: NDArray[np.float64]) -> None:  # fmt: skip
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["lon", "lat", "depth_m", "std_m"])
        for row in zip(lon, lat, depth, std):
            w.writerow([f"{row[0]:.7f}", f"{row[1]:.7f}", f"{row[2]:.3f}", f"{row[3]:.3f}"])


def _point(lon: float, lat: float, props: dict[str, Any]) -> dict[str, Any]:
    return {"type": "Feature", "geometry": {"type": "Point", "coordinates": [round(lon, 7), round(lat, 7)]},
            "properties": props}  # fmt: skip


def _grid_features(lon: NDArray[np.float64], lat: NDArray[np.float64],
                   depth: NDArray[np.float64], std: NDArray[np.float64]) -> list[dict[str, Any]]:  # fmt: skip
    return [
        _point(float(a), float(b), {"depth_m": round(float(d), 3), "std_m": round(float(s), 3)})
        for a, b, d, s in zip(lon, lat, depth, std)
    ]


def _sounding_features(s: Soundings) -> list[dict[str, Any]]:
    return [
        _point(float(s.lon[i]), float(s.lat[i]), {
            "boat": str(s.boat[i]), "time_utc": str(s.time_utc[i]), "depth_m": round(float(s.depth_m[i]), 3),
            "pass_id": int(s.pass_id[i]) if s.pass_id[i] >= 0 else None,
        })
        for i in range(len(s))
    ]  # fmt: skip


def _write_geojson(path: Path, features: list[dict[str, Any]]) -> None:
    doc = {"type": "FeatureCollection", "features": features}
    path.write_text(json.dumps(doc, separators=(",", ":"), allow_nan=False), encoding="utf-8")


def _write_geotiff(path: Path, grid: DepthGrid, frame: LocalFrame, cell_m: float) -> bool:
    """Write depth and std as a 2-band float32 GeoTIFF if rasterio is installed; return whether it did."""
    try:
        import rasterio
        from rasterio.crs import CRS
        from rasterio.transform import from_origin
    except ImportError:
        return False
    crs = CRS.from_proj4(f"+proj=aeqd +lat_0={frame.lat0} +lon_0={frame.lon0} +datum=WGS84 +units=m +no_defs")
    west, north = grid.x[0] - cell_m / 2, grid.y[-1] + cell_m / 2
    transform = from_origin(west, north, cell_m, cell_m)
    bands = np.stack([grid.depth_m[::-1], grid.std_m[::-1]]).astype(np.float32)  # rows from north down
    with rasterio.open(path, "w", driver="GTiff", height=bands.shape[1], width=bands.shape[2], count=2,
                       dtype="float32", crs=crs, transform=transform, nodata=np.nan) as dst:  # fmt: skip
        dst.write(bands)
        dst.set_band_description(1, "depth_m")
        dst.set_band_description(2, "std_m")
    return True
