"""Episodes on a network the harness did not generate, through ``--net/--route``
(test/data/sumo/highway_ramps): the planner takes the exit, drives on, and is judged."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from support.sumo import require_sumo

require_sumo()
pytestmark = pytest.mark.sumo

from cormcts_ros.planner import ConfigError, Maneuver  # noqa: E402
from cormcts_ros.tools.evaluate.cli import sumo_main  # noqa: E402
from cormcts_ros.worlds.outcome import EpisodeOutcome as Outcome  # noqa: E402
from cormcts_ros.worlds.sumo.harness import EGO_ID, SumoEpisode  # noqa: E402
from cormcts_ros.worlds.sumo.networks import RouteNetworkParams  # noqa: E402
from cormcts_ros.worlds.sumo.route_scenarios import route_episode_spec  # noqa: E402

NET_FILE = Path(__file__).parents[2] / "data" / "sumo" / "highway_ramps" / "highway_ramps.net.xml"
EXIT_ROUTE = "approach,merge,mid,diverge,off_ramp"
DRIVE_ON_ROUTE = "approach,merge,mid,diverge,main_out"


def _episodes(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]


def _run(out: Path, route: str, planners: str, episodes: int, *extra: str) -> list[dict]:
    argv = ["--net", str(NET_FILE), "--route", route, "--planners", planners]
    argv += ["--episodes", str(episodes), "--seed", "3", "--out", str(out), "--jobs", "1"]
    assert sumo_main(argv + ["--quiet", *extra]) == 0
    return _episodes(out)


def test_the_planner_takes_the_exit_without_collisions(tmp_path) -> None:
    episodes = _run(tmp_path / "exit", EXIT_ROUTE, "cor_mcts", 3)
    assert len(episodes) == 4 and {e["scenario"] for e in episodes} == {"highway_ramps"}
    for e in episodes:
        assert e["outcome"] == Outcome.EXIT_TAKEN.value, e["detail"]
        assert e["ego_collisions"] == 0 and e["final_edge"] == "off_ramp"
    family = [e for e in episodes if not e["nominal"]]
    assert sum(e["background_teleports"] for e in family) == 0
    assert any(e["lane_changes"] >= 2 for e in episodes), "from the through lane into the exit"


def test_staying_in_the_through_lane_misses_the_exit(tmp_path) -> None:
    (nominal,) = _run(tmp_path / "miss", EXIT_ROUTE, "scripted_keep_lane", 0)
    assert nominal["outcome"] == Outcome.MISSED_EXIT.value and nominal["final_edge"] == "main_out"


def test_driving_on_reaches_the_goal(tmp_path) -> None:
    episodes = _run(tmp_path / "on", DRIVE_ON_ROUTE, "cor_mcts", 2, "--demand-vph", "500")
    assert {e["outcome"] for e in episodes} == {Outcome.GOAL_REACHED.value}
    assert all(e["ego_collisions"] == 0 for e in episodes)


def test_traffic_comes_from_the_route_and_the_on_ramp() -> None:
    params = RouteNetworkParams(
        str(NET_FILE), tuple(EXIT_ROUTE.split(",")), demand_vph_per_lane=600
    )
    spec = route_episode_spec(params, seed=5)
    assert spec == route_episode_spec(params, seed=5), "seeded"
    assert {a.edge_id for a in spec.arrivals} == {"approach", "on_ramp"}
    assert spec.background and spec.lead is None and spec.ego_lane == 1  # SUMO lane 0 = band 1
    assert route_episode_spec(params, seed=5, nominal=True).arrivals == ()


def test_lane_changes_are_requested_in_sumo_lanes_of_the_ego_edge() -> None:
    """On `approach` lane 0 is band 1: a change to band 2 asks SUMO for lane 1."""
    params = RouteNetworkParams(str(NET_FILE), tuple(EXIT_ROUTE.split(",")))
    with SumoEpisode(route_episode_spec(params, seed=0, nominal=True)) as episode:
        assert episode.road.lane_at_d(episode.reading.d_m) == 1
        assert episode.command(Maneuver.CHANGE_LANE_LEFT)
        for _ in range(40):
            episode.step()
        assert episode.sim.vehicle.getLaneIndex(EGO_ID) == 1
        assert episode.road.lane_at_d(episode.reading.d_m) == 2
        assert episode.scene().ego.d_m == pytest.approx(episode.road.lane_center_d_m(2), abs=0.1)


def test_bad_net_options_are_clear_errors(tmp_path, capsys) -> None:
    assert sumo_main(["--net", str(NET_FILE), "--out", str(tmp_path), "--quiet"]) == 2
    assert "--route" in capsys.readouterr().err
    assert sumo_main(["--route", EXIT_ROUTE, "--out", str(tmp_path), "--quiet"]) == 2
    assert "need --net" in capsys.readouterr().err
    bad = ["--net", str(NET_FILE), "--route", "approach,mid", "--out", str(tmp_path), "--quiet"]
    assert sumo_main(bad) == 2 and "no connection" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="no lane 5"):
        route_episode_spec(RouteNetworkParams(str(NET_FILE), ("approach",), ego_lane=5), 0)
