"""Planar rotation helpers (yaw-only quaternions), shared by the adapters."""

from __future__ import annotations

import math

QUATERNION_MIN_NORM = 1e-6  # [-] below this a quaternion carries no orientation


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] of a (not necessarily normalised) quaternion; identity when it is degenerate."""
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if norm < QUATERNION_MIN_NORM:
        return 0.0
    x, y, z, w = x / norm, y / norm, z / norm, w / norm
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw_rad: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by ``yaw_rad`` about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw_rad), math.cos(0.5 * yaw_rad)


def wrap_angle_rad(angle_rad: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi
