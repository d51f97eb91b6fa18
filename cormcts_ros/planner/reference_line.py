"""Curved reference line in the world frame, and the road frame (s, d) along it.

A :class:`ReferenceLine` is the centre line of lane 0 sampled at a uniform arc-length
spacing: position, heading and curvature at stations ``s_offset_m + k * spacing_m``.
Between samples it is a cubic Hermite curve (positions with the sample tangents,
headings with the sample curvatures), so arcs and clothoids are reproduced to far below
a millimetre. Past either end it continues straight along the end tangent.

:class:`ReferenceLineFrame` implements the :class:`~cormcts_ros.planner.road.RoadFrame`
protocol on such a line: ``s`` [m] is the station of the nearest point of the line,
``d`` [m] the signed distance to it, positive to the left. Projection is vectorised:
a first guess from the nearest chord of a coarse copy of the line, then Newton steps on
the curve. docs/road_model.md gives the equations and the measured error.

Pure numpy (no rclpy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cormcts_ros.planner.config import ConfigError

DEFAULT_SPACING_M = 1.0  # [m] arc-length spacing of the resampled line
COARSE_SPACING_M = 10.0  # [m] chord length of the coarse line that gives the first guess
# [-] refinement steps: two leave < 1e-9 m on arcs, clothoids and S-curves of R >= 100 m
# (measured, docs/road_model.md); the third is margin for tighter polylines
NEWTON_ITERATIONS = 3
EXTENSION_M = 50.0  # [m] projection continues the line straight this far past each end
MIN_NEWTON_SLOPE = 0.1  # [-] lower bound of 1 - kappa * d (points near a centre of curvature)
MIN_POINT_GAP_M = 1e-6  # [m] consecutive polyline points closer than this are one point
END_FIT_POINTS = 4  # [-] the spline's end tangents are those of the cubic through 4 points
FINE_STEPS_PER_SAMPLE = 4  # [-] arc-length integration steps per output sample (polyline fit)
DEFAULT_MAX_LATERAL_ACCEL_MPS2 = 2.0  # [m/s^2] comfortable lateral acceleration in a bend
CURVE_SPEED_CAP_MPS = 70.0  # [m/s] curvature speed limit on (nearly) straight road (252 km/h)
GAUSS_NODES = np.array([-math.sqrt(0.6), 0.0, math.sqrt(0.6)])  # 3-point Gauss-Legendre
GAUSS_WEIGHTS = np.array([5.0, 8.0, 5.0]) / 9.0

FloatArray = np.ndarray


def wrap_angle_array_rad(angle_rad: FloatArray) -> FloatArray:
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(angle_rad, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def _wrap_angle_rad(angle_rad: float) -> float:
    """An angle wrapped to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def _hermite_basis(t: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """Cubic Hermite basis h00, h10, h01, h11 at t in [0, 1]."""
    t2 = t * t
    t3 = t2 * t
    return 2.0 * t3 - 3.0 * t2 + 1.0, t3 - 2.0 * t2 + t, 3.0 * t2 - 2.0 * t3, t3 - t2


@dataclass(frozen=True, eq=False)
class ReferenceLine:
    """A world-frame line sampled every ``spacing_m`` of arc length from ``s_offset_m``.

    ``heading_rad`` is continuous (unwrapped); ``curvature_per_m`` is positive for a left
    bend. Build one with :meth:`from_polyline` or the builders of
    :mod:`cormcts_ros.planner.road_geometry`.
    """

    s_offset_m: float  # [m] station of the first sample
    spacing_m: float  # [m] arc length between samples
    x_m: FloatArray  # [m] world x of the samples
    y_m: FloatArray  # [m] world y
    heading_rad: FloatArray  # [rad] world yaw of the line direction (unwrapped)
    curvature_per_m: FloatArray  # [1/m] d heading / d s

    def __post_init__(self) -> None:
        arrays = [
            np.array(a, dtype=float).reshape(-1)
            for a in (self.x_m, self.y_m, self.heading_rad, self.curvature_per_m)
        ]
        n = arrays[0].size
        if n < 2 or any(a.size != n for a in arrays):
            raise ConfigError("reference_line: needs >= 2 samples, the same number per array")
        if not all(np.isfinite(a).all() for a in arrays):
            raise ConfigError("reference_line: samples must be finite")
        if not (math.isfinite(self.spacing_m) and self.spacing_m > 0.0):
            raise ConfigError(f"reference_line.spacing_m: must be > 0, got {self.spacing_m!r}")
        if not math.isfinite(self.s_offset_m):
            raise ConfigError(f"reference_line.s_offset_m: must be finite, got {self.s_offset_m}")
        for name, array in zip(("x_m", "y_m", "heading_rad", "curvature_per_m"), arrays):
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        h = self.spacing_m
        cos_h, sin_h = np.cos(arrays[2]), np.sin(arrays[2])
        table = np.column_stack(
            (arrays[0], arrays[1], h * cos_h, h * sin_h, arrays[2], h * arrays[3], arrays[3])
        )  # per sample: x, y, h cos, h sin, heading, h kappa, kappa (one gather per segment end)
        object.__setattr__(self, "_table", table)
        object.__setattr__(self, "_rows", table.tolist())  # the scalar path, as Python floats
        object.__setattr__(self, "_chords", _coarse_chords(self, cos_h, sin_h))

    # --- construction ------------------------------------------------------------------

    @classmethod
    def from_polyline(
        cls,
        points_m: Any,
        s_offset_m: float = 0.0,
        spacing_m: float = DEFAULT_SPACING_M,
    ) -> ReferenceLine:
        """The C2 cubic spline through world points (N x 2, in driving order), resampled.

        Consecutive duplicate points are dropped; the spline is parametrised by chord
        length, with the end tangents of the cubic through the four end points; the
        stations are its arc length, the spacing is adjusted to divide it evenly.
        """
        points = np.asarray(points_m, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or not np.isfinite(points).all():
            raise ConfigError("reference_line: points must be a finite N x 2 array")
        keep = np.ones(len(points), dtype=bool)
        keep[1:] = np.hypot(*np.diff(points, axis=0).T) > MIN_POINT_GAP_M
        points = points[keep]
        if len(points) < 2:
            raise ConfigError("reference_line: needs at least 2 distinct points")
        if not (math.isfinite(spacing_m) and spacing_m > 0.0):
            raise ConfigError(f"reference_line.spacing_m: must be > 0, got {spacing_m!r}")
        knots_u = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))))
        tangents = _spline_tangents(knots_u, points)
        fine_u = _fine_parameters(knots_u, spacing_m / FINE_STEPS_PER_SAMPLE)
        fine_s = _arc_lengths(knots_u, points, tangents, fine_u)
        count = max(1, math.ceil(fine_s[-1] / spacing_m - 1e-9))
        spacing = fine_s[-1] / count
        sample_u = np.interp(np.arange(count + 1) * spacing, fine_s, fine_u)
        position, first, second = _spline_eval(knots_u, points, tangents, sample_u)
        heading = np.unwrap(np.arctan2(first[:, 1], first[:, 0]))
        speed = np.hypot(first[:, 0], first[:, 1])
        curvature = (first[:, 0] * second[:, 1] - first[:, 1] * second[:, 0]) / speed**3
        return cls(s_offset_m, spacing, position[:, 0], position[:, 1], heading, curvature)

    # --- properties ----------------------------------------------------------------------

    @property
    def sample_count(self) -> int:
        return int(self.x_m.size)

    @property
    def start_s_m(self) -> float:
        """Station of the first sample [m]."""
        return float(self.s_offset_m)

    @property
    def end_s_m(self) -> float:
        """Station of the last sample [m]."""
        return float(self.s_offset_m + (self.sample_count - 1) * self.spacing_m)

    @property
    def length_m(self) -> float:
        return float((self.sample_count - 1) * self.spacing_m)

    @property
    def stations_m(self) -> FloatArray:
        return self.s_offset_m + np.arange(self.sample_count) * self.spacing_m

    @property
    def points_m(self) -> FloatArray:
        """The samples as an N x 2 world polyline."""
        return np.column_stack((self.x_m, self.y_m))

    # --- evaluation ----------------------------------------------------------------------

    def evaluate(self, s_m: Any) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """(x, y, heading, curvature) at stations ``s_m``; straight past the ends; NaN where
        s is not finite."""
        s = np.asarray(s_m, dtype=float)
        flat = s.reshape(-1)
        finite = np.isfinite(flat)
        if not finite.all():
            flat = np.where(finite, flat, np.nan)
        inside = np.clip(np.where(finite, flat, self.s_offset_m), self.start_s_m, self.end_s_m)
        u = (inside - self.s_offset_m) / self.spacing_m
        k = np.minimum(u.astype(np.intp), self.sample_count - 2)  # u >= 0: truncation = floor
        t = u - k
        table = self._table  # type: ignore[attr-defined]
        a, b = table[k], table[k + 1]
        h00, h10, h01, h11 = _hermite_basis(t)
        px = h00 * a[:, 0] + h10 * a[:, 2] + h01 * b[:, 0] + h11 * b[:, 2]
        py = h00 * a[:, 1] + h10 * a[:, 3] + h01 * b[:, 1] + h11 * b[:, 3]
        heading = h00 * a[:, 4] + h10 * a[:, 5] + h01 * b[:, 4] + h11 * b[:, 5]
        curvature = a[:, 6] + t * (b[:, 6] - a[:, 6])
        excess = flat - inside  # non-zero only past the ends: continue along the end tangent
        if excess.any():
            px = px + excess * np.cos(heading)
            py = py + excess * np.sin(heading)
            curvature = np.where(excess != 0.0, 0.0, curvature)
        if not finite.all():
            px, py = np.where(finite, px, np.nan), np.where(finite, py, np.nan)
            heading = np.where(finite, heading, np.nan)
            curvature = np.where(finite, curvature, np.nan)
        shape = s.shape
        return (
            px.reshape(shape),
            py.reshape(shape),
            heading.reshape(shape),
            curvature.reshape(shape),
        )

    def evaluate_scalar(self, s_m: float) -> tuple[float, float, float, float]:
        """:meth:`evaluate` for one station, in plain Python floats."""
        if not math.isfinite(s_m):
            return math.nan, math.nan, math.nan, math.nan
        start, end = self.start_s_m, self.end_s_m
        inside = min(max(s_m, start), end)
        u = (inside - self.s_offset_m) / self.spacing_m
        k = min(int(u), self.sample_count - 2)
        t = u - k
        rows = self._rows  # type: ignore[attr-defined]
        a, b = rows[k], rows[k + 1]
        t2 = t * t
        t3 = t2 * t
        h00, h10, h01, h11 = (
            2.0 * t3 - 3.0 * t2 + 1.0,
            t3 - 2.0 * t2 + t,
            3.0 * t2 - 2.0 * t3,
            t3 - t2,
        )
        px = h00 * a[0] + h10 * a[2] + h01 * b[0] + h11 * b[2]
        py = h00 * a[1] + h10 * a[3] + h01 * b[1] + h11 * b[3]
        heading = h00 * a[4] + h10 * a[5] + h01 * b[4] + h11 * b[5]
        curvature = a[6] + t * (b[6] - a[6])
        excess = s_m - inside
        if excess != 0.0:
            px += excess * math.cos(heading)
            py += excess * math.sin(heading)
            curvature = 0.0
        return px, py, heading, curvature

    def project(self, x_m: Any, y_m: Any) -> tuple[FloatArray, FloatArray]:
        """(s, d) of world points: station and signed lateral offset of the nearest point.

        s is limited to EXTENSION_M past either end; non-finite points give NaN.
        """
        x, y = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
        with np.errstate(invalid="ignore", over="ignore"):  # inf / NaN inputs: NaN out
            s, d = self._project_flat(x.reshape(-1), y.reshape(-1))
        return s.reshape(x.shape), d.reshape(x.shape)

    def _project_flat(self, xf: FloatArray, yf: FloatArray) -> tuple[FloatArray, FloatArray]:
        s = self._first_guess(xf, yf)
        for _ in range(NEWTON_ITERATIONS):
            px, py, heading, curvature = self.evaluate(s)
            c, sn = np.cos(heading), np.sin(heading)
            ex, ey = xf - px, yf - py
            lateral = ey * c - ex * sn
            slope = np.maximum(1.0 - curvature * lateral, MIN_NEWTON_SLOPE)
            step = np.clip((ex * c + ey * sn) / slope, -COARSE_SPACING_M, COARSE_SPACING_M)
            s = np.clip(s + step, self.start_s_m - EXTENSION_M, self.end_s_m + EXTENSION_M)
        px, py, heading, _ = self.evaluate(s)
        return s, (yf - py) * np.cos(heading) - (xf - px) * np.sin(heading)

    def project_scalar(self, x_m: float, y_m: float) -> tuple[float, float]:
        """:meth:`project` for one point, in plain Python floats."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return math.nan, math.nan
        s = float(self._first_guess(np.array([x_m], dtype=float), np.array([y_m], dtype=float))[0])
        low, high = self.start_s_m - EXTENSION_M, self.end_s_m + EXTENSION_M
        for _ in range(NEWTON_ITERATIONS):
            px, py, heading, curvature = self.evaluate_scalar(s)
            c, sn = math.cos(heading), math.sin(heading)
            ex, ey = x_m - px, y_m - py
            lateral = ey * c - ex * sn
            slope = max(1.0 - curvature * lateral, MIN_NEWTON_SLOPE)
            step = min(max((ex * c + ey * sn) / slope, -COARSE_SPACING_M), COARSE_SPACING_M)
            s = min(max(s + step, low), high)
        px, py, heading, _ = self.evaluate_scalar(s)
        return s, (y_m - py) * math.cos(heading) - (x_m - px) * math.sin(heading)

    def _first_guess(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Station of the nearest point on the coarse chords (and the end extensions)."""
        ax, ay, dx, dy, inv_len2, s_a, s_len = self._chords  # type: ignore[attr-defined]
        rx, ry = x[:, None] - ax, y[:, None] - ay
        t = np.clip((rx * dx + ry * dy) * inv_len2, 0.0, 1.0)
        gap2 = (rx - t * dx) ** 2 + (ry - t * dy) ** 2
        best = np.argmin(gap2, axis=1)
        return s_a[best] + t[np.arange(x.size), best] * s_len[best]

    # --- derived lines -------------------------------------------------------------------

    def window(self, s_from_m: float, s_to_m: float) -> ReferenceLine:
        """The samples covering [s_from_m, s_to_m] (same stations), at least two."""
        if not s_to_m > s_from_m:
            raise ConfigError(f"reference_line.window: {s_to_m} must be after {s_from_m}")
        n = self.sample_count
        first = int(np.clip(math.floor((s_from_m - self.s_offset_m) / self.spacing_m), 0, n - 2))
        last = int(
            np.clip(math.ceil((s_to_m - self.s_offset_m) / self.spacing_m), first + 1, n - 1)
        )
        part = slice(first, last + 1)
        return ReferenceLine(
            self.s_offset_m + first * self.spacing_m,
            self.spacing_m,
            self.x_m[part],
            self.y_m[part],
            self.heading_rad[part],
            self.curvature_per_m[part],
        )

    def reanchored(self, s_offset_m: float) -> ReferenceLine:
        """The same geometry with the first sample at station ``s_offset_m``."""
        return ReferenceLine(
            s_offset_m, self.spacing_m, self.x_m, self.y_m, self.heading_rad, self.curvature_per_m
        )

    def transformed(self, origin_x_m: float, origin_y_m: float, yaw_rad: float) -> ReferenceLine:
        """The line moved rigidly: rotated by ``yaw_rad`` about the world origin, then shifted."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        return ReferenceLine(
            self.s_offset_m,
            self.spacing_m,
            origin_x_m + c * self.x_m - s * self.y_m,
            origin_y_m + s * self.x_m + c * self.y_m,
            self.heading_rad + yaw_rad,
            self.curvature_per_m,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ReferenceLine):
            return NotImplemented
        return (
            self.s_offset_m == other.s_offset_m
            and self.spacing_m == other.spacing_m
            and all(
                np.array_equal(a, b)
                for a, b in (
                    (self.x_m, other.x_m),
                    (self.y_m, other.y_m),
                    (self.heading_rad, other.heading_rad),
                    (self.curvature_per_m, other.curvature_per_m),
                )
            )
        )

    def __hash__(self) -> int:
        return hash((self.s_offset_m, self.spacing_m, self.sample_count, self.x_m.tobytes()))


@dataclass(frozen=True)
class ReferenceLineFrame:
    """The road frame of a :class:`ReferenceLine`: s along it, d to its left.

    Scalar methods implement :class:`~cormcts_ros.planner.road.RoadFrame`; the ``*_array``
    methods take and return numpy arrays (any shape, broadcast). Yaws are wrapped to
    [-pi, pi).
    """

    line: ReferenceLine
    frame_id: str = "map"

    # --- scalar (RoadFrame protocol) -----------------------------------------------------

    def to_road(self, x_m: float, y_m: float) -> tuple[float, float]:
        return self.line.project_scalar(float(x_m), float(y_m))

    def to_world(self, s_m: float, d_m: float) -> tuple[float, float, float]:
        px, py, heading, _ = self.line.evaluate_scalar(float(s_m))
        c, sn = math.cos(heading), math.sin(heading)
        return px - d_m * sn, py + d_m * c, _wrap_angle_rad(heading)

    def road_heading_rad(self, s_m: float) -> float:
        return _wrap_angle_rad(self.line.evaluate_scalar(float(s_m))[2])

    def curvature_per_m(self, s_m: float) -> float:
        """Curvature of the line at station s [1/m] (positive left, 0 past the ends)."""
        return self.line.evaluate_scalar(float(s_m))[3]

    def velocity_to_road(self, s_m: float, vx_mps: float, vy_mps: float) -> tuple[float, float]:
        """World velocity at station s -> (speed along the road, lateral speed d-dot) [m/s]."""
        heading = self.line.evaluate_scalar(float(s_m))[2]
        c, sn = math.cos(heading), math.sin(heading)
        return vx_mps * c + vy_mps * sn, vy_mps * c - vx_mps * sn

    # --- vectorised ----------------------------------------------------------------------

    def to_road_array(self, x_m: Any, y_m: Any) -> tuple[FloatArray, FloatArray]:
        """World positions -> (s, d) arrays."""
        return self.line.project(x_m, y_m)

    def to_world_array(self, s_m: Any, d_m: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(s, d) -> world (x, y, yaw of the road there)."""
        s, d = np.broadcast_arrays(np.asarray(s_m, dtype=float), np.asarray(d_m, dtype=float))
        px, py, heading, _ = self.line.evaluate(s)
        return px - d * np.sin(heading), py + d * np.cos(heading), wrap_angle_array_rad(heading)

    def heading_array(self, s_m: Any) -> FloatArray:
        """World yaw of the road direction at stations s."""
        return wrap_angle_array_rad(self.line.evaluate(s_m)[2])

    def curvature_array(self, s_m: Any) -> FloatArray:
        """Curvature at stations s [1/m] (positive left, 0 past the ends)."""
        return self.line.evaluate(s_m)[3]

    def velocity_to_road_array(
        self, s_m: Any, vx_mps: Any, vy_mps: Any
    ) -> tuple[FloatArray, FloatArray]:
        """World velocities at stations s -> (speed along the road, lateral speed d-dot).

        The station rate is ``speed_along / (1 - curvature * d)``; d-dot is exact.
        """
        heading = self.line.evaluate(s_m)[2]
        c, sn = np.cos(heading), np.sin(heading)
        vx, vy = np.asarray(vx_mps, dtype=float), np.asarray(vy_mps, dtype=float)
        return vx * c + vy * sn, vy * c - vx * sn

    def placed(
        self, origin_x_m: float, origin_y_m: float, heading_rad: float, frame_id: str
    ) -> ReferenceLineFrame:
        """This frame moved rigidly (rotate by ``heading_rad``, shift to the origin) into
        ``frame_id``."""
        return ReferenceLineFrame(
            self.line.transformed(origin_x_m, origin_y_m, heading_rad), frame_id
        )


def _coarse_chords(line: ReferenceLine, cos_h: FloatArray, sin_h: FloatArray) -> tuple:
    """Chords between every COARSE_SPACING_M-th sample, plus the straight end extensions.

    Returned as (ax, ay, dx, dy, 1 / length^2, station at a, station span).
    """
    n = line.sample_count
    stride = max(1, int(round(COARSE_SPACING_M / line.spacing_m)))
    idx = np.unique(np.append(np.arange(0, n, stride), n - 1))
    x = np.concatenate(
        (
            [line.x_m[0] - EXTENSION_M * cos_h[0]],
            line.x_m[idx],
            [line.x_m[-1] + EXTENSION_M * cos_h[-1]],
        )
    )
    y = np.concatenate(
        (
            [line.y_m[0] - EXTENSION_M * sin_h[0]],
            line.y_m[idx],
            [line.y_m[-1] + EXTENSION_M * sin_h[-1]],
        )
    )
    stations = np.concatenate(
        (
            [line.start_s_m - EXTENSION_M],
            line.s_offset_m + idx * line.spacing_m,
            [line.end_s_m + EXTENSION_M],
        )
    )
    dx, dy = np.diff(x), np.diff(y)
    return x[:-1], y[:-1], dx, dy, 1.0 / (dx * dx + dy * dy), stations[:-1], np.diff(stations)


# --- curvature speed limit -------------------------------------------------------------


@dataclass(frozen=True)
class CurvatureSpeedConfig:
    """Optional speed limit from the road's curvature: v <= sqrt(a_lat / |kappa|)."""

    enabled: bool = False  # off: the lanes' own limits only
    max_lateral_accel_mps2: float = DEFAULT_MAX_LATERAL_ACCEL_MPS2  # [m/s^2]
    max_speed_mps: float = CURVE_SPEED_CAP_MPS  # [m/s] the limit on straight road

    def __post_init__(self) -> None:
        for name in ("max_lateral_accel_mps2", "max_speed_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(
                    f"curvature_speed.{name}: must be a finite number > 0, got {value!r}"
                )


def curvature_speed_limit_mps(
    curvature_per_m: Any,
    max_lateral_accel_mps2: float = DEFAULT_MAX_LATERAL_ACCEL_MPS2,
    max_speed_mps: float = CURVE_SPEED_CAP_MPS,
) -> Any:
    """Speed at which the lateral acceleration v^2 |kappa| equals the bound, capped.

    A float for a scalar curvature, an array for an array.
    """
    kappa = np.abs(np.asarray(curvature_per_m, dtype=float))
    with np.errstate(divide="ignore"):
        limit = np.sqrt(max_lateral_accel_mps2 / kappa)
    limit = np.minimum(limit, max_speed_mps)
    return float(limit) if limit.ndim == 0 else limit


# --- cubic spline through a polyline ---------------------------------------------------


def _end_tangent(u: FloatArray, p: FloatArray) -> FloatArray:
    """d p / d u at u[0] of the polynomial through the first (up to) END_FIT_POINTS points."""
    nodes = u[: min(END_FIT_POINTS, len(u))] - u[0]
    weights = np.empty(nodes.size)
    weights[0] = np.sum(-1.0 / nodes[1:])  # derivative of the Lagrange basis at the first node
    for j in range(1, nodes.size):
        others = np.delete(nodes, [0, j])
        weights[j] = np.prod(-others) / (nodes[j] * np.prod(nodes[j] - others))
    return weights @ p[: nodes.size]


def _spline_tangents(u: FloatArray, p: FloatArray) -> FloatArray:
    """Knot derivatives of the clamped C2 cubic spline through ``p`` (N x 2) at ``u``."""
    n = len(u)
    tangents = np.empty_like(p)
    tangents[0] = _end_tangent(u, p)
    tangents[-1] = -_end_tangent(u[-1] - u[::-1], p[::-1])
    if n <= 2:
        return tangents
    h = np.diff(u)
    slope = np.diff(p, axis=0) / h[:, None]
    sub = h[1:]  # coefficient of m[i-1] in row i (i = 1..n-2)
    diag = 2.0 * (h[:-1] + h[1:])
    sup = h[:-1]  # coefficient of m[i+1]
    rhs = 3.0 * (h[1:, None] * slope[:-1] + h[:-1, None] * slope[1:])
    rhs[0] -= sub[0] * tangents[0]
    rhs[-1] -= sup[-1] * tangents[-1]
    m = n - 2
    c_prime = np.empty(m)
    d_prime = np.empty((m, 2))
    c_prime[0] = sup[0] / diag[0]
    d_prime[0] = rhs[0] / diag[0]
    for i in range(1, m):  # Thomas algorithm (the system is diagonally dominant)
        denom = diag[i] - sub[i] * c_prime[i - 1]
        c_prime[i] = sup[i] / denom
        d_prime[i] = (rhs[i] - sub[i] * d_prime[i - 1]) / denom
    inner = np.empty((m, 2))
    inner[-1] = d_prime[-1]
    for i in range(m - 2, -1, -1):
        inner[i] = d_prime[i] - c_prime[i] * inner[i + 1]
    tangents[1:-1] = inner
    return tangents


def _spline_eval(
    u: FloatArray, p: FloatArray, m: FloatArray, at: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Spline position, first and second derivative (each len(at) x 2) at parameters ``at``."""
    k = np.clip(np.searchsorted(u, at, side="right") - 1, 0, len(u) - 2)
    span = (u[k + 1] - u[k])[:, None]
    t = ((at - u[k]) / (u[k + 1] - u[k]))[:, None]
    h00, h10, h01, h11 = _hermite_basis(t)
    p0, p1, m0, m1 = p[k], p[k + 1], m[k] * span, m[k + 1] * span
    position = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
    t2 = t * t
    first = (
        (6.0 * t2 - 6.0 * t) * p0
        + (3.0 * t2 - 4.0 * t + 1.0) * m0
        + (6.0 * t - 6.0 * t2) * p1
        + (3.0 * t2 - 2.0 * t) * m1
    ) / span
    second = (
        (12.0 * t - 6.0) * p0 + (6.0 * t - 4.0) * m0 + (6.0 - 12.0 * t) * p1 + (6.0 * t - 2.0) * m1
    ) / span**2
    return position, first, second


def _fine_parameters(u: FloatArray, step_m: float) -> FloatArray:
    """Parameters splitting every knot interval into steps of at most ``step_m``."""
    pieces = [
        np.linspace(a, b, max(1, math.ceil((b - a) / step_m)), endpoint=False)
        for a, b in zip(u[:-1], u[1:])
    ]
    return np.concatenate(pieces + [u[-1:]])


def _arc_lengths(u: FloatArray, p: FloatArray, m: FloatArray, at: FloatArray) -> FloatArray:
    """Arc length of the spline from ``at[0]`` to each of ``at`` (3-point Gauss per step)."""
    mid, half = 0.5 * (at[1:] + at[:-1]), 0.5 * (at[1:] - at[:-1])
    nodes = (mid[:, None] + half[:, None] * GAUSS_NODES).reshape(-1)
    _, first, _ = _spline_eval(u, p, m, nodes)
    speed = np.hypot(first[:, 0], first[:, 1]).reshape(-1, 3)
    steps = half * (speed @ GAUSS_WEIGHTS)
    return np.concatenate(([0.0], np.cumsum(steps)))
