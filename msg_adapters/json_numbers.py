"""Numbers in the JSON payloads: JSON has no NaN or inf, so they travel as null."""

from __future__ import annotations

import math


def json_number(x: float | None) -> float | None:
    """``x`` as a JSON number; None, NaN and inf become null (None)."""
    return None if x is None or not math.isfinite(x) else float(x)
