"""Planar rotation helpers (yaw-only quaternions), shared by the adapters."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

QUATERNION_MIN_NORM = 1e-6  # [-] below this a quaternion carries no orientation


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] of a (not necessarily normalised) quaternion; identity when it is degenerate."""
    return float(yaw_from_quaternion_array(x, y, z, w))


def yaw_from_quaternion_array(x: Any, y: Any, z: Any, w: Any) -> np.ndarray:
    """Yaws [rad] of (not necessarily normalised) quaternions, element by element; 0 (the
    identity, as RViz reads it) where one is degenerate, NaN where one is not finite.

    atan2 does not change when both arguments are scaled by the squared norm, so the
    quaternions need no normalising.
    """
    x, y, z, w = (np.asarray(a, dtype=float) for a in (x, y, z, w))
    norm_sq = x * x + y * y + z * z + w * w
    with np.errstate(invalid="ignore", over="ignore"):
        yaw = np.arctan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)
    return np.where(norm_sq < QUATERNION_MIN_NORM * QUATERNION_MIN_NORM, 0.0, yaw)


def quaternion_from_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw_rad`` about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw_rad), math.cos(0.5 * yaw_rad)


def wrap_angle_rad(angle_rad: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi
