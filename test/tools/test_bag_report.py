"""The bag replay's report (no ROS): which recorded/replayed pairs are compared."""

from __future__ import annotations

from cormcts_ros.tools.bags import ReplayReport


def _report(
    recorded: list[str],
    replayed: list[str | None],
    rec_stop: list[str],
    rep_stop: list[str | None],
) -> ReplayReport:
    return ReplayReport(
        recorded=recorded,
        replayed=replayed,
        recorded_supervised=list(recorded),
        replayed_supervised=list(replayed),
        recorded_stop_reasons=rec_stop,
        replayed_stop_reasons=rep_stop,
    )


def test_a_pair_cut_at_a_deadline_on_either_side_is_not_compared() -> None:
    report = _report(
        ["KEEP", "STOP", "LEFT", "KEEP"],
        ["KEEP", "KEEP", "RIGHT", "KEEP"],
        ["node_budget", "deadline", "node_budget", "node_budget"],
        ["node_budget", "node_budget", "deadline", "node_budget"],
    )
    out = report.as_dict()
    assert (out["compared"], out["deadline_cut"], out["matches"]) == (2, 2, 2)
    assert out["mismatches"] == [] and out["agreement"] == 1.0


def test_a_node_bound_mismatch_is_reported_with_both_stop_reasons() -> None:
    report = _report(
        ["KEEP", "STOP", "LEFT"],
        ["KEEP", "KEEP", None],
        ["node_budget", "node_budget", "node_budget"],
        ["node_budget", "node_budget", None],
    )
    out = report.as_dict()
    assert (out["compared"], out["deadline_cut"], out["matches"]) == (2, 0, 1)
    assert out["mismatches"] == [
        {
            "index": 1,
            "recorded": "STOP",
            "replayed": "KEEP",
            "recorded_stop_reason": "node_budget",
            "replayed_stop_reason": "node_budget",
        }
    ]
    assert out["agreement"] == 0.5 and out["supervised_agreement"] == 0.5
