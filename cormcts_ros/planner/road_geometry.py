"""Reference-line builders: straight, arc, clothoid and S-curve, from a curvature profile.

Every builder describes the line by its curvature along s (piecewise linear: constant on
straights and arcs, linear on clothoids), integrates heading exactly and position with
3-point Gauss-Legendre per sample, and returns a :class:`ReferenceLine` sampled every
``spacing_m``. The pose ``(origin_x_m, origin_y_m, heading_rad)`` is the line's pose at
station s = 0; the line runs from ``start_s_m`` for ``length_m``. Curvature is positive
to the left (a left bend has a positive radius).

Pure numpy (no rclpy).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.reference_line import (
    DEFAULT_SPACING_M,
    GAUSS_NODES,
    GAUSS_WEIGHTS,
    ReferenceLine,
)


@dataclass(frozen=True)
class Placement:
    """Where a built line lies: its pose at s = 0, and the stations it spans."""

    origin_x_m: float = 0.0  # [m] world x at s = 0
    origin_y_m: float = 0.0  # [m] world y at s = 0
    heading_rad: float = 0.0  # [rad] world yaw at s = 0
    start_s_m: float = 0.0  # [m] station of the first point
    length_m: float = 500.0  # [m]
    spacing_m: float = DEFAULT_SPACING_M  # [m] sample spacing (adjusted to divide the length)

    def __post_init__(self) -> None:
        for name in ("origin_x_m", "origin_y_m", "heading_rad", "start_s_m"):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(f"geometry.{name}: must be finite, got {getattr(self, name)!r}")
        for name in ("length_m", "spacing_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(f"geometry.{name}: must be a finite number > 0, got {value!r}")


@dataclass(frozen=True)
class CurvatureProfile:
    """Curvature [1/m] piecewise linear through knots (s, kappa), constant beyond them.

    Equal consecutive stations make a step (an arc entered without a transition).
    """

    stations_m: tuple[float, ...]
    curvatures_per_m: tuple[float, ...]

    def __post_init__(self) -> None:
        s = np.asarray(self.stations_m, dtype=float)
        k = np.asarray(self.curvatures_per_m, dtype=float)
        if s.size == 0 or s.size != k.size:
            raise ConfigError("geometry: a curvature profile needs one curvature per station")
        if not (np.isfinite(s).all() and np.isfinite(k).all()) or np.any(np.diff(s) < 0.0):
            raise ConfigError("geometry: curvature stations must be finite and non-decreasing")
        if s.size == 1:  # one knot: constant curvature, as a zero-length piece
            object.__setattr__(self, "stations_m", (float(s[0]),) * 2)
            object.__setattr__(self, "curvatures_per_m", (float(k[0]),) * 2)

    def curvature_per_m(self, s_m: np.ndarray) -> np.ndarray:
        """kappa(s)."""
        knots_s, knots_k = self._knots()
        s = np.asarray(s_m, dtype=float)
        piece, t, _ = self._locate(s)
        kappa = knots_k[piece] + t * (knots_k[piece + 1] - knots_k[piece])
        kappa = np.where(s >= knots_s[-1], knots_k[-1], kappa)
        return np.where(s < knots_s[0], knots_k[0], kappa)

    def heading_change_rad(self, s_m: np.ndarray) -> np.ndarray:
        """Integral of kappa from the first knot to s (exact: kappa is piecewise linear)."""
        knots_s, knots_k = self._knots()
        s = np.asarray(s_m, dtype=float)
        lengths = np.diff(knots_s)
        cumulative = np.concatenate(
            ([0.0], np.cumsum(0.5 * (knots_k[:-1] + knots_k[1:]) * lengths))
        )
        piece, t, offset = self._locate(s)
        rise = knots_k[piece + 1] - knots_k[piece]
        inside = cumulative[piece] + offset * (knots_k[piece] + 0.5 * t * rise)
        before = knots_k[0] * np.minimum(s - knots_s[0], 0.0)
        after = knots_k[-1] * np.maximum(s - knots_s[-1], 0.0)
        return inside + before + after

    def _knots(self) -> tuple[np.ndarray, np.ndarray]:
        return (
            np.asarray(self.stations_m, dtype=float),
            np.asarray(self.curvatures_per_m, dtype=float),
        )

    def _locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Knot interval of each station (clamped to the knots), fraction and distance in it."""
        knots_s, _ = self._knots()
        piece = np.clip(np.searchsorted(knots_s, s, side="right") - 1, 0, knots_s.size - 2)
        length = knots_s[piece + 1] - knots_s[piece]
        offset = np.clip(s, knots_s[0], knots_s[-1]) - knots_s[piece]
        t = np.divide(offset, length, out=np.zeros(np.shape(s)), where=length > 0.0)
        return piece, t, offset


HeadingFunction = Callable[[np.ndarray], np.ndarray]


def line_from_profile(profile: CurvatureProfile, placement: Placement) -> ReferenceLine:
    """Integrate a curvature profile into a sampled line placed by ``placement``."""
    count = max(1, math.ceil(placement.length_m / placement.spacing_m - 1e-9))
    spacing = placement.length_m / count
    stations = placement.start_s_m + np.arange(count + 1) * spacing
    origin_turn = float(profile.heading_change_rad(np.asarray(0.0)))

    def heading(s: np.ndarray) -> np.ndarray:
        return placement.heading_rad + profile.heading_change_rad(s) - origin_turn

    x_rel, y_rel = _integrate_direction(stations, heading)
    anchor_x, anchor_y = _position_at_zero(stations, x_rel, y_rel, heading, spacing)
    return ReferenceLine(
        placement.start_s_m,
        spacing,
        placement.origin_x_m + x_rel - anchor_x,
        placement.origin_y_m + y_rel - anchor_y,
        heading(stations),
        profile.curvature_per_m(stations),
    )


def _gauss_step(
    a: np.ndarray, b: np.ndarray, heading: HeadingFunction
) -> tuple[np.ndarray, np.ndarray]:
    """Integrals of (cos, sin) of the heading over each [a, b]."""
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    nodes = mid[..., None] + half[..., None] * GAUSS_NODES
    theta = heading(nodes)
    return half * (np.cos(theta) @ GAUSS_WEIGHTS), half * (np.sin(theta) @ GAUSS_WEIGHTS)


def _integrate_direction(
    stations: np.ndarray, heading: HeadingFunction
) -> tuple[np.ndarray, np.ndarray]:
    """Positions relative to the first station (cumulative Gauss steps)."""
    dx, dy = _gauss_step(stations[:-1], stations[1:], heading)
    return np.concatenate(([0.0], np.cumsum(dx))), np.concatenate(([0.0], np.cumsum(dy)))


def _position_at_zero(
    stations: np.ndarray,
    x_rel: np.ndarray,
    y_rel: np.ndarray,
    heading: HeadingFunction,
    spacing_m: float,
) -> tuple[float, float]:
    """Relative position at s = 0, which may lie between samples or past the ends."""
    k = int(np.clip(np.searchsorted(stations, 0.0, side="right") - 1, 0, stations.size - 1))
    steps = max(1, math.ceil(abs(stations[k]) / spacing_m))
    edges = np.linspace(stations[k], 0.0, steps + 1)
    dx, dy = _gauss_step(edges[:-1], edges[1:], heading)
    return float(x_rel[k] + dx.sum()), float(y_rel[k] + dy.sum())


# --- the shapes ------------------------------------------------------------------------


def _curvature_of_radius(radius_m: float) -> float:
    if not (math.isfinite(radius_m) and radius_m != 0.0):
        raise ConfigError(f"geometry.radius_m: must be a finite non-zero radius, got {radius_m!r}")
    return 1.0 / radius_m


def straight_line(placement: Placement = Placement()) -> ReferenceLine:
    """A straight line along the placement's heading."""
    return line_from_profile(CurvatureProfile((0.0,), (0.0,)), placement)


def arc_line(
    radius_m: float,
    placement: Placement = Placement(),
    curve_start_s_m: float | None = None,
    transition_m: float = 0.0,
) -> ReferenceLine:
    """A circular arc of signed ``radius_m`` (left positive), straight before
    ``curve_start_s_m`` (default: curved throughout), entered over a clothoid of
    ``transition_m``."""
    kappa = _curvature_of_radius(radius_m)
    _non_negative(transition_m, "transition_m")
    start = placement.start_s_m if curve_start_s_m is None else curve_start_s_m
    return line_from_profile(
        CurvatureProfile((start, start + transition_m), (0.0, kappa))
        if start > placement.start_s_m or transition_m > 0.0
        else CurvatureProfile((start,), (kappa,)),
        placement,
    )


def clothoid_line(
    start_curvature_per_m: float,
    end_curvature_per_m: float,
    placement: Placement = Placement(),
) -> ReferenceLine:
    """Curvature linear in s from the first to the last point of the line."""
    first = placement.start_s_m
    return line_from_profile(
        CurvatureProfile(
            (first, first + placement.length_m), (start_curvature_per_m, end_curvature_per_m)
        ),
        placement,
    )


def s_curve_line(
    radius_m: float,
    placement: Placement = Placement(),
    curve_start_s_m: float = 0.0,
    arc_length_m: float = 150.0,
    transition_m: float = 50.0,
) -> ReferenceLine:
    """Straight, a bend of ``radius_m`` then the opposite bend, straight again; clothoid
    transitions of ``transition_m`` into, between (twice as long) and out of the arcs."""
    kappa = _curvature_of_radius(radius_m)
    _non_negative(transition_m, "transition_m")
    _non_negative(arc_length_m, "arc_length_m")
    s0, t, a = curve_start_s_m, transition_m, arc_length_m
    stations = (s0, s0 + t, s0 + t + a, s0 + 3 * t + a, s0 + 3 * t + 2 * a, s0 + 4 * t + 2 * a)
    return line_from_profile(
        CurvatureProfile(stations, (0.0, kappa, kappa, -kappa, -kappa, 0.0)), placement
    )


def _non_negative(value: float, name: str) -> None:
    if not (math.isfinite(value) and value >= 0.0):
        raise ConfigError(f"geometry.{name}: must be a finite number >= 0, got {value!r}")
