"""The paper's qualitative result, closed loop on the nominal scenarios (Fig. 5c/d).

COR-MCTS is checked with the core settings of both shipped node profiles (paper: 50
nodes; vehicle: 3000 nodes, mixed-return backup). Scenario 1 (lane_end): the paper's
fixed-horizon COR-MP overtakes and gets stuck in the ending left lane; COR-MCTS keeps its
lane and drives on. Scenario 2 (exit): COR-MP
overtakes and misses the exit; COR-MCTS keeps its lane and takes the exit. Open road:
COR-MCTS overtakes the slow lead and is about as fast as the rule-based driver.

The COR-MP failures are NOT reproduced in this world (xfail, strict): our COR-MP's
objective resource sees the lane end / the exit within its 5 s horizon, so after
overtaking it falls back behind the lead and succeeds. Deterministic: nominal instances,
the planners' fixed seeds, node budget (not the wall-clock deadline) binding.
"""

from __future__ import annotations

import dataclasses

import pytest
import yaml

from cormcts_ros.planner import Maneuver, PlannerConfig
from cormcts_ros.ros.params import core_config_from_values
from cormcts_ros.tools.evaluate.planners import make_eval_planner
from cormcts_ros.worlds.scenario import load_scenario
from cormcts_ros.worlds.sim import (
    EpisodeOutcome,
    EpisodeRun,
    episode_record,
    run_episode,
)
from support.paths import REPO_ROOT as ROOT

LEFT_LANE_D_M = 3.5
KEPT_LANE_MAX_D_M = 0.5  # [m] never moved more than this toward the left lane
# [-] COR-MCTS's mean speed on open_road within this fraction of idm_mobil's
SPEED_TOLERANCE = 0.05
COR_MP_NOT_REPRODUCED = (
    "COR-MP failure not reproduced in our world: our COR-MP's objective resource sees the lane "
    "end / the exit "
    "within its 5 s horizon, so after overtaking it falls back behind the lead and succeeds; "
    "lead, lane end and "
    "exit distances were scanned over 100-200 m and COR-MP never got stuck or missed the exit. "
    "Strict: this "
    "turns red if COR-MP starts failing as in the paper."
)


PROFILES = (
    "paper",
    "vehicle",
)  # the core settings of config/planner_paper.yaml and planner.yaml (the node's defaults)


def profile_config(profile: str) -> PlannerConfig:
    """The core configuration a shipped node profile runs, with a 1 s deadline so that the
    node budget binds (deterministic on a loaded machine)."""
    name = "planner_paper.yaml" if profile == "paper" else "planner.yaml"
    values = yaml.safe_load((ROOT / "config" / name).read_text(encoding="utf-8"))["/**"][
        "ros__parameters"
    ]
    config = core_config_from_values(values)
    return dataclasses.replace(
        config, search=dataclasses.replace(config.search, time_budget_s=1.0)
    )


def closed_loop(scenario: str, planner: str, profile: str = "paper") -> EpisodeRun:
    return run_episode(
        load_scenario(scenario).nominal(), make_eval_planner(planner, profile_config(profile))
    )


def describe(run: EpisodeRun) -> str:
    """The decision stream and path, for the failure message (what the planner did)."""
    lines = [
        f"{run.planner} on {run.instance.name}: {run.outcome.value} after {run.duration_s:.1f} s"
    ]
    last = None
    tr = run.trace
    for plan in run.plans:
        if plan.maneuver != last:
            k = min(int(round(plan.time_s / 0.1)), len(tr.s_m) - 1)
            lines.append(
                f"  t={plan.time_s:5.1f}s s={tr.s_m[k]:6.1f} d={tr.d_m[k]:4.2f} "
                f"v={tr.speed_mps[k]:5.2f} "
                f"-> {Maneuver(plan.maneuver).name}"
            )
            last = plan.maneuver
    return "\n".join(lines)


@pytest.mark.xfail(strict=True, reason=COR_MP_NOT_REPRODUCED)
@pytest.mark.parametrize(
    "scenario,failure", [("lane_end", EpisodeOutcome.STUCK), ("exit", EpisodeOutcome.MISSED_EXIT)]
)
def test_cor_mp_overtakes_and_fails(scenario: str, failure: EpisodeOutcome) -> None:
    run = closed_loop(scenario, "cor_mp")
    assert run.lane_changes >= 1 and max(run.trace.d_m) >= LEFT_LANE_D_M - 1e-6, describe(run)
    assert run.outcome is failure, describe(run)
    assert run.instance.road.lane_at_d(run.trace.d_m[-1]) == 1, describe(
        run
    )  # it ended in the left lane


@pytest.mark.parametrize("profile", PROFILES)
@pytest.mark.parametrize(
    "scenario,success",
    [("lane_end", EpisodeOutcome.GOAL_REACHED), ("exit", EpisodeOutcome.EXIT_TAKEN)],
)
def test_cor_mcts_keeps_its_lane_and_succeeds(
    scenario: str, success: EpisodeOutcome, profile: str
) -> None:
    run = closed_loop(scenario, "cor_mcts", profile)
    assert run.outcome is success, describe(run)
    assert run.lane_changes == 0 and max(run.trace.d_m) <= KEPT_LANE_MAX_D_M, describe(run)


@pytest.mark.parametrize("profile", PROFILES)
def test_cor_mcts_overtakes_on_open_road_about_as_fast_as_idm_mobil(profile: str) -> None:
    mcts, idm = (
        closed_loop("open_road", "cor_mcts", profile),
        closed_loop("open_road", "idm_mobil"),
    )
    assert mcts.outcome is EpisodeOutcome.GOAL_REACHED, describe(mcts)
    assert mcts.lane_changes >= 1 and max(mcts.trace.d_m) >= LEFT_LANE_D_M - 1e-6, describe(mcts)
    assert idm.outcome is EpisodeOutcome.GOAL_REACHED, describe(idm)
    mcts_speed = episode_record(mcts, 0.1, nominal=True)["mean_speed_mps"]
    idm_speed = episode_record(idm, 0.1, nominal=True)["mean_speed_mps"]
    assert abs(mcts_speed - idm_speed) <= SPEED_TOLERANCE * idm_speed, (
        mcts_speed,
        idm_speed,
        describe(mcts),
    )
