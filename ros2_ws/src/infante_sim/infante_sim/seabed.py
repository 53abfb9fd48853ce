"""The seabed as data: a depth grid, made by a script or read from a user's GeoTIFF (pure core, no rclpy).

**Frame**: the grid lies in the mission's local NED frame: ``north`` and ``east`` [m] from the
origin, the depth [m, positive down] from the mean surface. :meth:`Seabed.depth_at` interpolates
bilinearly (scipy's ``RegularGridInterpolator``: a well-kept implementation rather than our own) and
holds the edge's value beyond the grid; :meth:`Seabed.slope_at` is the gradient of that surface.

**Synthetic seabeds** (:func:`synthetic_seabed`): a mean depth, a plane slope (a grade in % along a
direction), ridges (Gaussian across their axis: a height, a width, where they lie), and a fractal
roughness (spectral synthesis: a power-law spectrum ``k^-beta`` with a random phase per wave number,
scaled to an RMS height; seeded, so a seabed repeats exactly).

**A user's bathymetry** (:func:`read_bathymetry`): a single-band GeoTIFF or NetCDF grid of elevation
(negative below the sea, as GEBCO and EMODnet give it) or of depth, read with rasterio (GDAL's
readers, in its wheel: the format's georeferencing, its nodata, its CRS). A projected CRS in metres
(UTM) is shifted to its centre; a geographic one (degrees) is mapped to local metres about the origin
as the GNSS fixes are (:func:`infante_core.frames.ned_from_geodetic`: the same flat Earth, so that a
fix and the map agree).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
from infante_core.errors import InfanteError


class SeabedError(InfanteError, ValueError):
    """A seabed that cannot be made or read; the message names the field or the file and the value."""


@dataclasses.dataclass(frozen=True)
class Seabed:
    """A depth grid in local NED: ``north_m`` (N,) and ``east_m`` (E,) ascending, ``depth_m`` (N, E) [m, down]."""

    north_m: np.ndarray
    east_m: np.ndarray
    depth_m: np.ndarray
    source: str = "synthetic"

    def __post_init__(self) -> None:
        n, e, d = (np.asarray(a, dtype=float) for a in (self.north_m, self.east_m, self.depth_m))
        if n.ndim != 1 or e.ndim != 1 or len(n) < 2 or len(e) < 2 or d.shape != (len(n), len(e)):
            raise SeabedError(f"seabed grid must be north (N>=2,), east (E>=2,) and depth (N, E), got "
                              f"{n.shape}, {e.shape}, {d.shape}")
        if not (np.all(np.diff(n) > 0) and np.all(np.diff(e) > 0)):
            raise SeabedError("seabed grid's north and east must be strictly ascending")
        if not np.all(np.isfinite(d)):
            raise SeabedError(f"seabed depth has {int(np.sum(~np.isfinite(d)))} non-finite cell(s) (nodata left in?)")
        if np.any(d <= 0):
            raise SeabedError(f"seabed depth must be below the surface (> 0 m); its shallowest is {float(d.min()):g} m")
        from scipy.interpolate import RegularGridInterpolator

        object.__setattr__(self, "_interp", RegularGridInterpolator((n, e), d, method="linear", bounds_error=False,
                                                                   fill_value=None))
        object.__setattr__(self, "_bounds", (float(n[0]), float(n[-1]), float(e[0]), float(e[-1])))

    def depth_at(self, north_m, east_m):
        """The seabed's depth [m] under (north, east) [m] (scalars or arrays of one shape); the edge's beyond it."""
        n0, n1, e0, e1 = self._bounds
        n = np.clip(np.asarray(north_m, dtype=float), n0, n1)
        e = np.clip(np.asarray(east_m, dtype=float), e0, e1)
        out = self._interp(np.stack([n, e], axis=-1))
        return float(np.asarray(out).reshape(-1)[0]) if n.ndim == 0 and e.ndim == 0 else out

    def slope_at(self, north_m: float, east_m: float, step_m: float = 1.0) -> tuple[float, float]:
        """The seabed's gradient (d depth / d north, d depth / d east) [-] at a point, by central differences."""
        h = step_m
        dn = (self.depth_at(north_m + h, east_m) - self.depth_at(north_m - h, east_m)) / (2 * h)
        de = (self.depth_at(north_m, east_m + h) - self.depth_at(north_m, east_m - h)) / (2 * h)
        return float(dn), float(de)

    def profile(self, north_m: np.ndarray, east_m: np.ndarray) -> np.ndarray:
        """The depths along a track (arrays of points)."""
        return np.asarray(self.depth_at(north_m, east_m), dtype=float)


def _positive(name: str, value, low: float = 0.0, high: float = 1e6, strict: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or not (value > low if strict else value >= low) or value > high:
        raise SeabedError(f"seabed {name} must be a finite number {'>' if strict else '>='} {low:g} and <= {high:g}, "
                          f"got {value!r}")
    return float(value)


def synthetic_seabed(mean_depth_m: float = 60.0, slope_pct: float = 0.0, slope_direction_rad: float = 0.0,
                     slope_from_m: float | None = None, slope_to_m: float | None = None, ridges: tuple = (),
                     roughness_rms_m: float = 0.0, roughness_beta: float = 3.0,
                     north_m: tuple[float, float] = (-200.0, 1400.0), east_m: tuple[float, float] = (-400.0, 400.0),
                     cell_m: float = 5.0, seed: int = 0) -> Seabed:
    """A seabed made by a script (see the module docstring).

    ``slope_pct``: the grade [%] the seabed deepens along ``slope_direction_rad`` (from north) through the
    origin, or only between ``slope_from_m`` and ``slope_to_m`` along that direction (flat at
    ``mean_depth_m`` before, at the slope's end depth after); ``ridges``: mappings
    ``{height_m, width_m, north_m, direction_rad}`` (a ridge rising ``height_m`` above the seabed, its
    crest through (north_m, 0) along ``direction_rad``, Gaussian across with sigma ``width_m``);
    ``roughness_rms_m`` and ``roughness_beta`` the fractal roughness's RMS [m] and the spectrum's exponent;
    the grid spans ``north_m`` x ``east_m`` [m] at ``cell_m``.
    """
    _positive("mean_depth_m", mean_depth_m, 0.0, 11000.0)
    _positive("slope_pct", abs(slope_pct), 0.0, 100.0, strict=False)
    _positive("roughness_rms_m", roughness_rms_m, 0.0, 100.0, strict=False)
    _positive("roughness_beta", roughness_beta, 0.0, 6.0)
    _positive("cell_m", cell_m, 0.0, 1000.0)
    n = np.arange(north_m[0], north_m[1] + 0.5 * cell_m, cell_m)
    e = np.arange(east_m[0], east_m[1] + 0.5 * cell_m, cell_m)
    if len(n) < 2 or len(e) < 2 or len(n) * len(e) > 4_000_000:
        raise SeabedError(f"seabed grid of {len(n)} x {len(e)} cells: at least 2 x 2, at most 4 000 000")
    N, E = np.meshgrid(n, e, indexing="ij")
    along = N * math.cos(slope_direction_rad) + E * math.sin(slope_direction_rad)
    if slope_from_m is None and slope_to_m is None:
        depth = mean_depth_m + slope_pct / 100.0 * along
    else:
        start = float(slope_from_m) if slope_from_m is not None else float(along.min())
        end = float(slope_to_m) if slope_to_m is not None else float(along.max())
        if not (math.isfinite(start) and math.isfinite(end) and start < end):
            raise SeabedError(f"seabed slope_from_m {slope_from_m!r} must be before slope_to_m {slope_to_m!r}")
        depth = mean_depth_m + slope_pct / 100.0 * (np.clip(along, start, end) - start)
    for i, ridge in enumerate(ridges):
        if not isinstance(ridge, dict) or set(ridge) - {"height_m", "width_m", "north_m", "direction_rad"}:
            raise SeabedError(f"seabed ridges[{i}] must be a mapping of height_m, width_m, north_m, direction_rad, "
                              f"got {ridge!r}")
        height = _positive(f"ridges[{i}].height_m", ridge.get("height_m", 10.0), 0.0, 1000.0)
        width = _positive(f"ridges[{i}].width_m", ridge.get("width_m", 20.0), 0.0, 10000.0)
        direction = float(ridge.get("direction_rad", math.pi / 2))  # default: across a northward track
        across = ((N - float(ridge.get("north_m", 500.0))) * math.sin(direction) - E * math.cos(direction))
        depth = depth - height * np.exp(-0.5 * (across / width) ** 2)
    if roughness_rms_m > 0:
        rng = np.random.default_rng(seed)
        kn = np.fft.fftfreq(len(n), d=cell_m)
        ke = np.fft.rfftfreq(len(e), d=cell_m)
        k = np.hypot(*np.meshgrid(kn, ke, indexing="ij"))
        amplitude = np.where(k > 0, np.maximum(k, 1e-12) ** (-roughness_beta / 2.0), 0.0)
        spectrum = amplitude * np.exp(2j * math.pi * rng.random(k.shape))
        field = np.fft.irfft2(spectrum, s=(len(n), len(e)))
        depth = depth + field * (roughness_rms_m / max(float(np.std(field)), 1e-12))
    if np.any(depth <= 0.5):
        raise SeabedError(f"seabed reaches the surface (shallowest {float(depth.min()):.2f} m): deepen "
                          "mean_depth_m or lower the ridges")
    return Seabed(n, e, depth, source="synthetic")


def read_bathymetry(path: str | Path, origin_lat_lon: tuple[float, float] | None = None,
                    values: str = "elevation") -> Seabed:
    """A seabed from a single-band GeoTIFF or NetCDF grid (rasterio).

    ``values`` "elevation" (negative below the sea) or "depth".

    ``origin_lat_lon`` [deg] the local frame's origin for a geographic grid (default: its centre); a
    projected grid (metres) has its origin at its centre. Raises SeabedError naming the file and what is
    wrong (not a raster, no CRS, nodata cells, land).
    """
    import rasterio

    path = Path(path)
    if values not in ("elevation", "depth"):
        raise SeabedError(f"seabed values must be 'elevation' or 'depth', got {values!r}")
    try:
        with rasterio.open(path) as src:
            if src.count < 1:
                raise SeabedError(f"{path}: no band to read")
            band = src.read(1, masked=True).astype(float)
            crs, transform = src.crs, src.transform
            rows, cols = src.height, src.width
    except rasterio.errors.RasterioIOError as exc:
        raise SeabedError(f"{path}: not a raster rasterio reads ({' '.join(str(exc).split())[:120]})") from None
    if crs is None:
        raise SeabedError(f"{path}: the raster has no CRS (a bathymetry needs its georeferencing)")
    if np.ma.is_masked(band) and band.mask.any():
        raise SeabedError(f"{path}: {int(band.mask.sum())} nodata cell(s) (crop the grid to the survey area)")
    grid = np.asarray(band.filled(np.nan))
    depth = -grid if values == "elevation" else grid
    xs = transform.c + transform.a * (np.arange(cols) + 0.5)  # cell centres (north-up rasters)
    ys = transform.f + transform.e * (np.arange(rows) + 0.5)
    if transform.b != 0 or transform.d != 0:
        raise SeabedError(f"{path}: a rotated raster (its transform has shear terms): warp it north-up first")
    if crs.is_geographic:
        from infante_core.frames import ned_from_geodetic

        lat0, lon0 = origin_lat_lon or (float(np.mean(ys)), float(np.mean(xs)))
        north = np.array([ned_from_geodetic(float(lat), lon0, lat0, lon0)[0] for lat in ys])
        east = np.array([ned_from_geodetic(lat0, float(lon), lat0, lon0)[1] for lon in xs])
    else:
        north, east = ys - float(np.mean(ys)), xs - float(np.mean(xs))
    if north[0] > north[-1]:  # rasters run from the top row (north) down
        north, depth = north[::-1], depth[::-1, :]
    if east[0] > east[-1]:
        east, depth = east[::-1], depth[:, ::-1]
    return Seabed(np.ascontiguousarray(north), np.ascontiguousarray(east), np.ascontiguousarray(depth),
                  source=str(path))
