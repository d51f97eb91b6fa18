"""Shared helpers of the SUMO tests: the skip rule and short, fixed-seed episodes."""

from __future__ import annotations

import pytest

SUMO_SKIP_REASON = (
    "the SUMO extra is not installed (pip install -e '.[sumo]': eclipse-sumo, libsumo, sumolib)"
)


def require_sumo() -> None:
    """Skip the calling module, with the reason, when libsumo or sumolib cannot be imported.

    Call at module level, before importing anything that needs SUMO at run time.
    """
    pytest.importorskip("libsumo", reason=SUMO_SKIP_REASON)
    pytest.importorskip("sumolib", reason=SUMO_SKIP_REASON)
