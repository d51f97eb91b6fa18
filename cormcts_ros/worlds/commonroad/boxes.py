"""Oriented boxes in the world frame: our overlap test (separating axes), vectorised.

Two rectangles are apart when, on one of the four axes of their sides, the distance of
their centres exceeds the sum of their half extents projected on it; boxes that only
touch are apart (as the own world's boxes). The drivability checker's ``RectOBB`` gives
the same answers (test/worlds/commonroad/test_scoring.py).
"""

from __future__ import annotations

import numpy as np


def boxes_overlap(
    x_m: float,
    y_m: float,
    yaw_rad: float,
    length_m: float,
    width_m: float,
    xs_m: np.ndarray,
    ys_m: np.ndarray,
    yaws_rad: np.ndarray,
    lengths_m: np.ndarray,
    widths_m: np.ndarray,
) -> np.ndarray:
    """Which of the boxes (arrays) overlap the one box (scalars), as a bool array."""
    xs, ys = np.asarray(xs_m, dtype=float), np.asarray(ys_m, dtype=float)
    yaws = np.asarray(yaws_rad, dtype=float)
    half_l, half_w = (
        0.5 * np.asarray(lengths_m, dtype=float),
        0.5 * np.asarray(widths_m, dtype=float),
    )
    dx, dy = xs - x_m, ys - y_m
    a_axes = ((np.cos(yaw_rad), np.sin(yaw_rad)), (-np.sin(yaw_rad), np.cos(yaw_rad)))
    b_long = (np.cos(yaws), np.sin(yaws))
    b_lat = (-np.sin(yaws), np.cos(yaws))
    apart = np.zeros(xs.shape, dtype=bool)
    for axis_x, axis_y in a_axes + (b_long, b_lat):
        centre = np.abs(dx * axis_x + dy * axis_y)
        reach_a = 0.5 * length_m * np.abs(a_axes[0][0] * axis_x + a_axes[0][1] * axis_y) + (
            0.5 * width_m * np.abs(a_axes[1][0] * axis_x + a_axes[1][1] * axis_y)
        )
        reach_b = half_l * np.abs(b_long[0] * axis_x + b_long[1] * axis_y) + half_w * np.abs(
            b_lat[0] * axis_x + b_lat[1] * axis_y
        )
        apart |= centre >= reach_a + reach_b
    return ~apart
