"""The fault campaign (``python -m cormcts_ros.faults``) on two quick cases against a live
planner_node process: one dropped object (WARN, planned) and stale stamps (ERROR, fallback)."""

from __future__ import annotations

from pathlib import Path

import pytest

from cormcts_ros.tools.faults import markdown_table, run_campaign

pytestmark = [pytest.mark.ros, pytest.mark.integration]

CASES = ("duplicate_id", "stale_stamps")
FAULT_S = 2.0  # [s] per case: long enough for ~15 cycles at 10 Hz after the settle time


def test_quick_campaign_rows(tmp_path: Path) -> None:
    report = run_campaign(CASES, FAULT_S, tmp_path)
    rows = {r["case"]: r for r in report["rows"]}
    assert list(rows) == list(CASES), report
    for row in rows.values():
        assert row["survived"] and row["recovery_s"] is not None, row
        assert row["cycles"] >= 5 and row["rss_before_kib"] and row["rss_after_kib"], row
        assert row["latency_p50_ms"] is not None and row["latency_max_ms"] is not None, row
    dup = rows["duplicate_id"]
    assert dup["as_expected"], dup
    assert dup["values_worst"] == "WARN" and dup["diag_worst"] == "WARN", dup
    assert dup["fallback_cycles"] == 0 and "duplicate_id: 1" in dup["note"], dup
    stale = rows["stale_stamps"]
    assert stale["as_expected"], stale
    assert stale["values_worst"] == "ERROR" and stale["diag_worst"] == "ERROR", stale
    assert stale["fallback_cycles"] == stale["cycles"], stale
    table = markdown_table(report)
    assert table.count("\n| `") == len(CASES) and "RSS before" in table
