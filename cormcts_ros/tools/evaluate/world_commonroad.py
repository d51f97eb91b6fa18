"""CommonRoad scenario files (:mod:`cormcts_ros.worlds.commonroad`) as an evaluation world.

``--scenarios`` names CommonRoad XML files or directories of them. Each planning problem
of a file is one episode; with ``--ego-from-recorded all|ID,...`` each recorded vehicle
(on the road for at least ``--min-recorded-s``) is one instead. Episodes are grouped by
scenario: a converted file's own scenario and case (``source`` =
``cormcts_ros:<name>:<nominal|family>:<episode>:<seed>``, whose seed also seeds the
planner), else the file's stem (a planning problem is a nominal case, recorded vehicles a
family). ``--episodes`` and ``--nominal`` do not apply: the files are the episodes.
"""

from __future__ import annotations

import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import Any, Sequence

from cormcts_ros.planner.config import ConfigError, PlannerConfig, config_from_dict, config_to_dict
from cormcts_ros.planner.supervisor import SupervisorConfig
from cormcts_ros.tools.evaluate.planners import SUMO_DRIVER, make_eval_planner
from cormcts_ros.tools.evaluate.tasks import EpisodeTask, episode_seed
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.episode import EpisodeConfig

NAME = "commonroad"
DEFAULT_PLANNERS: tuple[str, ...] = ("cor_mp", "cor_mcts", "cor_mcts_no_pruning", "idm_mobil")
DEFAULT_RATE_HZ = EpisodeConfig().replan_rate_hz
PROCESS_START = "fork"  # nothing here holds state that must not be forked
TRAFFIC_MODES: tuple[str, ...] = ("replay", "reactive")
DEFAULT_TRAFFIC = "replay"  # the benchmark's way
DEFAULT_MIN_RECORDED_S = 5.0  # [s] a recorded vehicle must be on the road this long
ERROR_OUTCOME = "error"


def available() -> str:
    """'' when the CommonRoad packages are importable, else the reason they are not."""
    try:
        import commonroad.common.reader.file_reader_xml  # noqa: F401
        import commonroad_dc.pycrcc  # noqa: F401
    except ImportError as exc:  # pragma: no cover - depends on the environment
        return (
            f"the CommonRoad packages are not installed ({exc}); see requirements-commonroad.txt"
        )
    return ""


def default_scenarios() -> tuple[str, ...]:
    raise ConfigError("--scenarios: the CommonRoad world needs FILE_OR_DIR (CommonRoad XML)")


def _header(path: Path) -> tuple[str, list[int]]:
    """(source attribute, planning-problem ids) of a CommonRoad XML file, read cheaply."""
    source, problems = "", []
    for event, element in ElementTree.iterparse(path, events=("start",)):
        if element.tag == "commonRoad":
            source = element.get("source", "")
        elif element.tag == "planningProblem":
            problems.append(int(element.get("id")))
    return source, problems


def _label(path: Path, source: str) -> tuple[str, bool | None, int | None, int | None]:
    from cormcts_ros.worlds.commonroad.convert import SourceTag

    tag = SourceTag.parse(source)
    if tag is None:
        return path.stem, None, None, None
    return tag.scenario, tag.nominal, tag.episode, tag.seed


def resolve_scenarios(names_or_paths: Sequence[str], options: dict[str, Any]) -> list[str]:
    """Scenario names of the files; the files go to ``options["commonroad_files"]``."""
    reason = available()
    if reason:
        raise ConfigError(reason)
    from cormcts_ros.worlds.commonroad.files import scenario_files

    files: list[str] = []
    labels: list[str] = []
    for item in names_or_paths:
        for path in scenario_files(item):
            label = _label(path, _header(path)[0])[0]
            files.append(str(path.resolve()))
            if label not in labels:
                labels.append(label)
    options["commonroad_files"] = files
    return labels


def check(
    scenarios: Sequence[str], planners: Sequence[str], rate_hz: float, options: dict[str, Any]
) -> None:
    """Raise ConfigError for what this world cannot run."""
    if SUMO_DRIVER in planners:
        raise ConfigError(f"planner: {SUMO_DRIVER} runs in SUMO only (--world sumo)")
    config_from_dict(WorldConfig, options.get("world_config"))
    EpisodeConfig(rate_hz)
    if options.get("traffic", DEFAULT_TRAFFIC) not in TRAFFIC_MODES:
        raise ConfigError(f"--traffic: one of {', '.join(TRAFFIC_MODES)}")
    if float(options.get("min_recorded_s", DEFAULT_MIN_RECORDED_S)) < 0.0:
        raise ConfigError("--min-recorded-s: must be >= 0")


def recorded_selection(text: str | None) -> str | list[int] | None:
    """``--ego-from-recorded``: None, "all" or a list of vehicle ids (ConfigError if not)."""
    if text is None:
        return None
    if text.strip() == "all":
        return "all"
    try:
        ids = [int(item) for item in text.split(",") if item.strip()]
    except ValueError as exc:
        raise ConfigError(f"--ego-from-recorded: 'all' or vehicle ids, got {text!r}") from exc
    if not ids:
        raise ConfigError("--ego-from-recorded: 'all' or vehicle ids")
    return ids


def build_tasks(
    planners: Sequence[str],
    base_seed: int,
    planner_config: PlannerConfig,
    decision_rate_hz: float,
    supervisor: bool,
    options: dict[str, Any],
) -> list[EpisodeTask]:
    """One task per planning problem (or recorded vehicle) of every file, per planner."""
    from cormcts_ros.worlds.commonroad.episode_setup import replaceable_vehicles

    selection = options.get("ego_from_recorded")
    min_s = float(options.get("min_recorded_s", DEFAULT_MIN_RECORDED_S))
    cases: list[tuple[str, bool, int, int, dict[str, Any]]] = []
    for file in options.get("commonroad_files", []):
        path = Path(file)
        source, problems = _header(path)
        label, nominal, episode, seed = _label(path, source)
        if selection is None:
            for k, problem_id in enumerate(problems):
                case_seed = base_seed if seed is None else seed
                cases.append(
                    (
                        label,
                        True if nominal is None else nominal,
                        episode or k,
                        case_seed,
                        {"file": file, "planning_problem_id": problem_id},
                    )
                )
            continue
        vehicles = replaceable_vehicles(path, min_s)
        if selection != "all":
            vehicles = [v for v in vehicles if v in set(selection)]
        for vehicle_id in vehicles:
            cases.append(
                (
                    label,
                    False,
                    vehicle_id,
                    episode_seed(base_seed, label, vehicle_id),
                    {"file": file, "recorded_vehicle_id": vehicle_id},
                )
            )
    shared = {k: v for k, v in options.items() if k != "commonroad_files"}
    tasks = []
    for label, nominal, episode, seed, where in cases:
        config = config_to_dict(_with_seed(planner_config, seed))
        for planner in planners:
            tasks.append(
                EpisodeTask(
                    NAME,
                    label,
                    planner,
                    nominal,
                    episode,
                    seed,
                    config,
                    decision_rate_hz,
                    supervisor,
                    False,
                    {**shared, **where},
                )
            )
    return tasks


def _with_seed(config: PlannerConfig, seed: int) -> PlannerConfig:
    import dataclasses

    return dataclasses.replace(config, search=dataclasses.replace(config.search, seed=seed))


def run(task: EpisodeTask) -> tuple[dict[str, Any], None]:
    """Run one episode (an exception becomes an ``error`` record, never hidden)."""
    from cormcts_ros.worlds.commonroad.episode import run_commonroad_episode
    from cormcts_ros.worlds.commonroad.episode_setup import problem_episode, recorded_episode
    from cormcts_ros.worlds.sim.metrics import episode_record

    start = time.perf_counter()
    options = task.world_options
    base = {
        **task.record_header(NAME),
        "file": options["file"],
        "traffic_mode": options.get("traffic", DEFAULT_TRAFFIC),
    }
    try:
        if "recorded_vehicle_id" in options:
            episode = recorded_episode(
                options["file"], int(options["recorded_vehicle_id"]), task.seed
            )
        else:
            episode = problem_episode(
                options["file"], options.get("planning_problem_id"), task.seed
            )
        planner = make_eval_planner(
            task.planner,
            config_from_dict(PlannerConfig, task.planner_config),
            SupervisorConfig() if task.supervisor else None,
        )
        world_config = config_from_dict(WorldConfig, options.get("world_config"))
        result = run_commonroad_episode(
            episode,
            planner,
            base["traffic_mode"],
            EpisodeConfig(task.decision_rate_hz),
            world_config,
            options.get("solutions_dir"),
        )
    except Exception as exc:  # noqa: BLE001 - reported as an 'error' record, never hidden
        return {
            **base,
            "outcome": ERROR_OUTCOME,
            "success": False,
            "detail": f"{type(exc).__name__}: {exc}",
            "duration_s": 0.0,
            "distance_m": 0.0,
            "mean_speed_mps": 0.0,
            "lane_changes": 0,
            "lane_changes_per_km": 0.0,
            "time_to_complete_s": None,
            "plans": 0,
            "plan_times_ms": [],
            "wall_time_s": round(time.perf_counter() - start, 3),
        }, None
    record = episode_record(result.run, result.dt_s, task.nominal, task.episode)
    record.update(base)
    record.update(result.scores)
    record.update(_progress(result))
    record.update(
        scenario_id=episode.scenario_id,
        planning_problem_id=episode.planning_problem_id,
        replaced_vehicle_id=episode.replaced_vehicle_id,
        reactive_vehicles=len(result.reactive_ids),
        detail=result.run.outcome.value,
        wall_time_s=round(time.perf_counter() - start, 3),
    )
    return record, None


def _progress(result) -> dict[str, Any]:  # noqa: ANN001 - a CommonRoadRun
    """The ego's progress along the road, against the replaced driver's if any."""
    trace = result.run.trace
    progress = trace.s_m[-1] - trace.s_m[0]
    human = result.episode.recorded_progress_m
    return {
        "progress_m": round(progress, 3),
        "recorded_progress_m": None if human is None else round(human, 3),
        "progress_ratio": None if not human else round(progress / human, 4),
        "recorded_time_s": result.episode.recorded_time_s,
    }


def commonroad_extras(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The own world's aggregates (at-fault collisions among them) plus the CommonRoad
    scores (drivability-checker collisions, goals reached per the planning problem)."""
    from cormcts_ros.worlds.sim.metrics import aggregate

    ok = [r for r in records if r["outcome"] != ERROR_OUTCOME]
    if not ok:
        return {}
    row = aggregate(ok)
    goals = [r["cr_goal_reached"] for r in ok if r.get("cr_goal_reached") is not None]
    ratios = [r["progress_ratio"] for r in ok if r.get("progress_ratio") is not None]
    row.update(
        traffic_mode=ok[0].get("traffic_mode"),
        dc_collisions=sum(1 for r in ok if r.get("dc_collision")),
        cr_goal_reached_rate=sum(goals) / len(goals) if goals else None,
        progress_ratio_mean=sum(ratios) / len(ratios) if ratios else None,
    )
    return row
