"""ROS parameters of the planner node: declarations, validation, and the typed settings.

Every parameter is declared with a ``ParameterDescriptor`` (description with units,
ranges, read-only flag). Values are turned into frozen, validated settings by pure
functions (:func:`road_settings_from_values`, :func:`planning_settings_from_values`),
which raise :class:`ParamsError` naming the offending key. The node calls them at
startup (a bad params file stops it with that message) and in its on-set callback (an
invalid runtime update is rejected with that message and the old values stay).

Parameter groups (docs/ros_interface.md lists them all):

- node: ``planner_name``, ``planning_rate_hz``, ``stale_timeout_s``, ``fallback_maneuver``,
  ``objects_namespace``, ``log_decisions``;
- road and mission (read-only): ``scenario`` (a shipped scenario name or a file; when
  non-empty the road and mission come from it), otherwise ``road.*`` and ``mission.*``;
  ``road_frame.*`` places the straight road in the world frame;
- core: ``core.<section>.<field>``, generated from the core's config dataclasses
  (``core.search.node_budget``, ``core.profit.weights.safety``...), validated by the core;
- supervisor (runtime-changeable): ``supervisor.enabled`` and ``supervisor.<field>`` /
  ``supervisor.gate.<field>``, generated from the core's ``SupervisorConfig`` and
  ``SafetyGateConfig`` (commitment, gap-model gate, margin, hold time, hysteresis, stuck
  recovery);
- debug (runtime-changeable): ``debug.dump_tree``, ``debug.tree_max_depth``.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import re
import typing
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

from cormcts_ros.planner import (
    PLANNER_NAMES,
    ConfigError,
    ExitRamp,
    Intersection,
    Lane,
    Maneuver,
    Mission,
    PlannerConfig,
    Road,
    RoadFrame,
    StraightRoadFrame,
    config_from_dict,
    config_to_dict,
)
from cormcts_ros.planner.profiles import VEHICLE_RATE_HZ, VEHICLE_STALE_TIMEOUT_S, vehicle_config
from cormcts_ros.planner.supervisor import SupervisorConfig
from cormcts_ros.ros.input_checks import InputChecks
from cormcts_ros.worlds.scenario import (
    KPH_PER_MPS,
    load_scenario,
    mission_from_dict,
)


class ParamsError(ConfigError):
    """A parameter is unknown, of the wrong type, or has an invalid value (message names it)."""


CORE_PREFIX = "core."
INPUT_PREFIX = "input."
ROAD_SOURCE = "road.source"
ROAD_SOURCE_NONE = "none"  # no road given: the node plans nothing and reports ERROR
ROAD_SOURCES: tuple[str, ...] = ("", "scenario", "parameters", "map", "topic")
MAP_PATH = "road.map_path"
ROUTE_LANELET_IDS = "road.route_lanelet_ids"
MAP_PROJECTORS: tuple[str, ...] = ("utm", "local_cartesian")
DEFAULT_WINDOW_BEHIND_M = 100.0  # [m]
DEFAULT_WINDOW_AHEAD_M = 400.0  # [m]
MAX_WINDOW_M = 600.0  # [m] the map corridor's margin (cormcts_ros.maps WindowConfig)
MAP_KEYS = (  # road.* keys that belong to the map source, not to road.source parameters
    MAP_PATH,
    ROUTE_LANELET_IDS,
    "road.map_projector",
    "road.map_origin_lat_deg",
    "road.map_origin_lon_deg",
    "road.window_behind_m",
    "road.window_ahead_m",
)
QOS_OVERRIDES_PREFIX = "qos_overrides."  # declared by rclpy for topics with QoS overriding
STRICT_PARAMETERS = "strict_parameters"
MANEUVER_TRANSIENT_LOCAL = "maneuver_transient_local"
SUPERVISOR_PREFIX = "supervisor."
SUPERVISOR_ENABLED = "supervisor.enabled"
GATE_MESSAGE_PREFIX = "safety_gate"  # the core's SafetyGateConfig names its errors like this
MAX_SUPERVISOR_VALUE = 1e6  # [-] upper end of the declared ranges of the supervisor's numbers
SUPERVISOR_DESCRIPTIONS = {  # fields the core documents without an inline comment
    "gate.enabled": "Check lane changes with the planner's gap model (core.gap.*) on the current "
    "scene: the braking a new follower would need, the ego's braking toward its new leader",
    "commit_lane_changes": "Carry a started lane change on until the ego is in the target lane: "
    "keep-lane choices pass, the planner's opposite change becomes its best keep-lane maneuver "
    "(or abort it back when the gate finds the gap unsafe)",
}
DEFAULT_TREE_MAX_DEPTH = 3  # [-] tree levels below the root in the optional debug tree dump
FALLBACK_CHOICES: tuple[str, ...] = ("KEEP_LANE_DECELERATE", "STOP", "KEEP_LANE_SAME_SPEED")
MISSION_KINDS: tuple[str, ...] = ("drive_on", "take_exit", "turn_left")
DEFAULT_LANE_SPEED_MPS = 50.0 / KPH_PER_MPS  # [m/s] the paper's 50 km/h
MAX_RATE_HZ = 50.0  # [Hz] beyond this the node cannot publish and plan in time


@dataclass(frozen=True)
class ParamSpec:
    """One declared parameter. ``default`` None means an array that may be left empty."""

    name: str
    default: Any
    description: str
    # "double", "integer", "bool", "string", "double_array", "integer_array", "string_array"
    kind: str = ""
    read_only: bool = False
    min_value: float | None = None
    max_value: float | None = None
    choices: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.kind:
            object.__setattr__(self, "kind", kind_of(self.default))


def kind_of(value: Any) -> str:
    """The parameter kind of a Python default value."""
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "integer"
    if isinstance(value, float):
        return "double"
    if isinstance(value, str):
        return "string"
    raise TypeError(f"no parameter kind for {value!r}")


# --- node and road parameters -----------------------------------------------------------


def node_specs() -> list[ParamSpec]:
    """Node-level parameters (runtime-changeable)."""
    return [
        ParamSpec(
            "planner_name",
            "cor_mcts",
            f"Planner: one of {', '.join(PLANNER_NAMES)}.",
            choices=PLANNER_NAMES,
        ),
        ParamSpec(
            "planning_rate_hz",
            VEHICLE_RATE_HZ,
            "[Hz] Planning timer rate; the period must exceed core.search.time_budget_s.",
            min_value=0.01,
            max_value=MAX_RATE_HZ,
        ),
        ParamSpec(
            "stale_timeout_s",
            VEHICLE_STALE_TIMEOUT_S,
            "[s] An input received longer ago than this is stale: fallback and diagnostics ERROR.",
            min_value=0.01,
            max_value=60.0,
        ),
        ParamSpec(
            "fallback_maneuver",
            "KEEP_LANE_DECELERATE",
            "Maneuver published when inputs are missing, stale or invalid: one of "
            f"{', '.join(FALLBACK_CHOICES)}.",
            choices=FALLBACK_CHOICES,
        ),
        ParamSpec(
            "objects_namespace",
            "objects",
            "Marker namespace of the tracked objects in perception/objects ('' = every "
            "namespace).",
        ),
        ParamSpec(
            "log_decisions", True, "Log every decision with its per-maneuver values (INFO)."
        ),
    ]


def road_specs() -> list[ParamSpec]:
    """Road, mission and road-frame parameters (read-only: set them at startup)."""
    ro = {"read_only": True}
    return [
        ParamSpec(
            ROAD_SOURCE,
            "",
            "Where the road comes from: scenario (the scenario parameter), parameters "
            "(road.* and mission.*), map (a Lanelet2 map and route: road.map_path, "
            "road.route_lanelet_ids or a goal pose), topic (the road a stack publishes on "
            "road/lanes), or '' = scenario when scenario is set, "
            "map when road.map_path is set, parameters when any road.* / mission.* is given, "
            "else none: no road, nothing to act on (diagnostics ERROR).",
            **ro,
        ),
        ParamSpec(
            "scenario",
            "",
            "Scenario whose road and mission are used: a shipped name (lane_end, exit, "
            "intersection_left_turn, open_road, and their *_curved variants) or a scenario "
            "file path.",
            **ro,
        ),
        ParamSpec(
            MAP_PATH,
            "",
            "road.source map: the Lanelet2 map file (.osm, as Autoware uses; docs/lanelet2.md).",
            **ro,
        ),
        ParamSpec(
            ROUTE_LANELET_IDS,
            None,
            "road.source map: the route as lanelet ids in driving order ([] = route to the "
            "goal pose on goal_pose from the ego's position).",
            kind="integer_array",
            **ro,
        ),
        ParamSpec(
            "road.map_projector",
            "utm",
            "road.source map, maps without local_x/local_y point tags: utm or "
            "local_cartesian about the origin.",
            choices=MAP_PROJECTORS,
            **ro,
        ),
        ParamSpec(
            "road.map_origin_lat_deg",
            math.nan,
            "[deg] road.source map: projector origin latitude (nan: the map file's "
            "geoReference, else its first point).",
            **ro,
        ),
        ParamSpec(
            "road.map_origin_lon_deg",
            math.nan,
            "[deg] road.source map: projector origin longitude (nan: as the latitude).",
            **ro,
        ),
        ParamSpec(
            "road.window_behind_m",
            DEFAULT_WINDOW_BEHIND_M,
            "[m] road.source map: the rolling road window reaches this far behind the ego.",
            min_value=0.0,
            max_value=MAX_WINDOW_M,
            **ro,
        ),
        ParamSpec(
            "road.window_ahead_m",
            DEFAULT_WINDOW_AHEAD_M,
            "[m] road.source map: the rolling road window reaches this far ahead of the ego "
            "(the planning horizon and more).",
            min_value=1.0,
            max_value=MAX_WINDOW_M,
            **ro,
        ),
        ParamSpec(
            "road_frame.frame_id",
            "map",
            "World frame of the road and of every input (inputs in another frame are rejected).",
            **ro,
        ),
        ParamSpec(
            "road_frame.origin_x_m",
            0.0,
            "[m] World x of the road origin (s = 0 on the centre of lane 0).",
            **ro,
        ),
        ParamSpec("road_frame.origin_y_m", 0.0, "[m] World y of the road origin.", **ro),
        ParamSpec(
            "road_frame.heading_rad",
            0.0,
            "[rad] World yaw of the road direction (s grows along it).",
            min_value=-math.pi,
            max_value=math.pi,
            **ro,
        ),
        ParamSpec(
            "road.lane_widths_m",
            [3.5, 3.5],
            "[m] Lane widths, lane 0 = rightmost (one entry per lane).",
            kind="double_array",
            **ro,
        ),
        ParamSpec(
            "road.lane_speed_limits_mps",
            [DEFAULT_LANE_SPEED_MPS] * 2,
            "[m/s] Speed limit per lane.",
            kind="double_array",
            **ro,
        ),
        ParamSpec(
            "road.lane_start_s_m",
            [-math.inf, -math.inf],
            "[m] Station where each lane starts (-.inf: before the horizon).",
            kind="double_array",
            **ro,
        ),
        ParamSpec(
            "road.lane_end_s_m",
            [math.inf, 160.0],
            "[m] Station where each lane ends (.inf: it does not).",
            kind="double_array",
            **ro,
        ),
        ParamSpec(
            "road.exit_from_lanes",
            None,
            "Lane each exit ramp leaves from (one entry per exit; [] = none).",
            kind="integer_array",
            **ro,
        ),
        ParamSpec(
            "road.exit_diverge_start_s_m",
            None,
            "[m] Station where each exit's diverge window opens.",
            kind="double_array",
            **ro,
        ),
        ParamSpec(
            "road.exit_diverge_end_s_m",
            None,
            "[m] Station where each exit's diverge window closes.",
            kind="double_array",
            **ro,
        ),
        ParamSpec("road.exit_names", None, "Name of each exit.", kind="string_array", **ro),
        ParamSpec(
            "road.intersection.enabled", False, "Whether the road ends at an intersection.", **ro
        ),
        ParamSpec(
            "road.intersection.stop_line_s_m",
            180.0,
            "[m] Station of the intersection's stop line.",
            **ro,
        ),
        ParamSpec(
            "road.intersection.left_turn_lane",
            1,
            "Lane that turns left at the stop line.",
            min_value=0,
            max_value=16,
            **ro,
        ),
        ParamSpec("road.intersection.name", "intersection", "Name of the intersection.", **ro),
        ParamSpec(
            "mission.kind",
            "drive_on",
            f"Mission: one of {', '.join(MISSION_KINDS)}.",
            choices=MISSION_KINDS,
            **ro,
        ),
        ParamSpec(
            "mission.exit_index",
            0,
            "Exit to take (index into road.exit_*) when mission.kind is take_exit.",
            min_value=0,
            max_value=64,
            **ro,
        ),
        ParamSpec(
            "mission.window_m",
            5.0,
            "[m] turn_left: be in the turn lane this long before the stop line.",
            min_value=0.0,
            max_value=1000.0,
            **ro,
        ),
    ]


# --- core parameters, generated from the core's dataclasses -------------------------------

_FIELD_COMMENT = re.compile(r"^\s+(\w+):\s*[^=#]+=\s*[^#]*#\s*(.*)$")
_FIELD = re.compile(r"^\s+(\w+):\s*[^=#]+=")
_COMMENT_LINE = re.compile(r"^\s+#\s?(.*)$")
_UNIT_SUFFIXES = (
    ("_mps2", "m/s^2"),
    ("_mps", "m/s"),
    ("_w_per_kg", "W/kg"),
    ("_hz", "Hz"),
    ("_rad", "rad"),
    ("_s", "s"),
    ("_m", "m"),
)
CORE_RANGES: dict[str, tuple[float, float]] = {  # curated ranges of the core parameters
    "search.node_budget": (2, 1_000_000),
    "search.time_budget_s": (0.0, 1.0),
    "search.discount": (0.0, 1.0),
    "search.max_depth": (1, 100),
    "search.seed": (0, 2**31 - 1),
    "prediction.max_agents": (0, 10_000),
}


def _field_comments(cls: type) -> dict[str, str]:
    """The comments of a dataclass's fields (the core documents units there): the comment
    on the field's line, else the comment lines right above it."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    comments: dict[str, str] = {}
    above: list[str] = []
    for line in source.splitlines():
        comment_line = _COMMENT_LINE.match(line)
        if comment_line:
            above.append(comment_line.group(1).strip())
            continue
        inline, field_line = _FIELD_COMMENT.match(line), _FIELD.match(line)
        if inline:
            comments[inline.group(1)] = inline.group(2).strip()
        elif field_line and above:
            comments[field_line.group(1)] = " ".join(above)
        above = []
    return comments


def _unit_of(name: str) -> str:
    for suffix, unit in _UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return "-"


def dataclass_specs(
    config: Any,
    name_prefix: str,
    prefix: str = "",
    ranges: Mapping[str, tuple[float, float]] | None = None,
    origin: str = "core",
) -> list[ParamSpec]:
    """One parameter per scalar field of a (nested) config dataclass, named ``<name_prefix><dotted
    field>``."""
    ranges = ranges or {}
    specs: list[ParamSpec] = []
    hints = typing.get_type_hints(type(config))
    comments = _field_comments(type(config))
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        dotted = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(hints[f.name]):
            specs += dataclass_specs(value, name_prefix, f"{dotted}.", ranges, origin)
            continue
        comment = comments.get(f.name, "")
        unit = _unit_of(f.name)
        if not comment.startswith("["):
            comment = f"[{unit}] {comment}".strip()
        low, high = ranges.get(dotted, (None, None))
        specs.append(
            ParamSpec(
                f"{name_prefix}{dotted}",
                value,
                f"{comment} ({origin} {dotted}; validated by the planner core)",
                min_value=low,
                max_value=high,
            )
        )
    return specs


def core_specs(config: PlannerConfig | None = None, prefix: str = "") -> list[ParamSpec]:
    """One parameter per scalar field of the core config, named ``core.<section>.<field>``;
    the defaults are the vehicle profile's (:func:`.profiles.vehicle_config`), the node's."""
    return dataclass_specs(
        config if config is not None else vehicle_config(), CORE_PREFIX, prefix, CORE_RANGES
    )


def supervisor_specs() -> list[ParamSpec]:
    """``supervisor.enabled`` and one parameter per field of the core's SupervisorConfig (gate
    under ``gate.``)."""
    config = SupervisorConfig()
    specs = []
    for spec in dataclass_specs(config, SUPERVISOR_PREFIX, origin="supervisor"):
        field_name = spec.name[len(SUPERVISOR_PREFIX) :]
        if field_name in SUPERVISOR_DESCRIPTIONS:
            spec = dataclasses.replace(
                spec,
                description=f"{SUPERVISOR_DESCRIPTIONS[field_name]} (supervisor "
                f"{field_name}; validated by the planner core)",
            )
        if spec.kind == "double":
            spec = dataclasses.replace(spec, min_value=0.0, max_value=MAX_SUPERVISOR_VALUE)
        specs.append(spec)
    return [
        ParamSpec(
            SUPERVISOR_ENABLED,
            True,
            "Run every decision through the tactical supervisor (lane-change commitment, "
            "gap-model safety gate, lane-change margin, "
            "hold time, hysteresis, stuck recovery); false = publish the planner's choice as is.",
        )
    ] + specs


def debug_specs() -> list[ParamSpec]:
    """Parameters of the ``planner/debug`` output."""
    return [
        ParamSpec(
            "debug.dump_tree",
            False,
            "Include the search tree (tree_to_dict of the last plan) in planner/debug.",
        ),
        ParamSpec(
            "debug.tree_max_depth",
            DEFAULT_TREE_MAX_DEPTH,
            "[-] Tree levels below the root in the planner/debug tree dump.",
            min_value=0,
            max_value=100,
        ),
    ]


def input_specs() -> list[ParamSpec]:
    """One parameter per field of :class:`InputChecks`, named ``input.<field>``."""
    return [
        dataclasses.replace(
            spec, description=spec.description.replace("; validated by the planner core", "")
        )
        for spec in dataclass_specs(InputChecks(), INPUT_PREFIX, origin="input")
    ]


def interface_specs() -> list[ParamSpec]:
    """How the node meets its stack: parameter strictness, the maneuver's durability."""
    ro = {"read_only": True}
    return [
        ParamSpec(
            STRICT_PARAMETERS,
            False,
            "Stop at startup on a parameter this node does not declare (false: warn and ignore "
            "it, so stack-wide /** parameter files may carry other nodes' keys).",
            **ro,
        ),
        ParamSpec(
            MANEUVER_TRANSIENT_LOCAL,
            False,
            "Publish planner/maneuver transient-local (latched: a late subscriber gets the last "
            "decision); qos_overrides./<ns>/planner/maneuver.publisher.durability also sets it.",
            **ro,
        ),
    ]


def planner_specs() -> list[ParamSpec]:
    """Every parameter of the planner node."""
    return (
        node_specs()
        + interface_specs()
        + input_specs()
        + road_specs()
        + core_specs()
        + supervisor_specs()
        + debug_specs()
    )


# --- settings -------------------------------------------------------------------------------


@dataclass(frozen=True)
class RoadSettings:
    """Where the road is and what the ego must do on it (fixed, or the map's window now)."""

    frame: RoadFrame  # straight, or the curved line of a scenario's geometry / map window
    road: Road
    mission: Mission
    source: str  # "scenario lane_end (/path/lane_end.yaml)", "parameters", "map ..."
    lane_ids: tuple[tuple[int, ...], ...] | None = None  # map: each lane's lanelet ids


@dataclass(frozen=True)
class PlanningSettings:
    """Everything the planning cycle needs besides the road (runtime-changeable)."""

    planner_name: str
    planning_rate_hz: float
    stale_timeout_s: float
    fallback_maneuver: Maneuver
    objects_namespace: str
    log_decisions: bool
    core: PlannerConfig
    supervisor_enabled: bool = True
    supervisor: SupervisorConfig = dataclasses.field(default_factory=SupervisorConfig)
    dump_tree: bool = False
    tree_max_depth: int = DEFAULT_TREE_MAX_DEPTH
    inputs: InputChecks = dataclasses.field(default_factory=InputChecks)

    @property
    def period_s(self) -> float:
        return 1.0 / self.planning_rate_hz


def _require(condition: bool, key: str, message: str) -> None:
    if not condition:
        raise ParamsError(f"{key}: {message}")


def planning_settings_from_values(values: Mapping[str, Any]) -> PlanningSettings:
    """Validated planning settings from parameter values (raises :class:`ParamsError`)."""
    name = values["planner_name"]
    _require(
        name in PLANNER_NAMES,
        "planner_name",
        f"must be one of {', '.join(PLANNER_NAMES)}, got {name!r}",
    )
    rate = float(values["planning_rate_hz"])
    _require(
        math.isfinite(rate) and 0.0 < rate <= MAX_RATE_HZ,
        "planning_rate_hz",
        f"must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate!r}",
    )
    stale = float(values["stale_timeout_s"])
    _require(
        math.isfinite(stale) and stale > 0.0,
        "stale_timeout_s",
        f"must be a finite number > 0 s, got {stale!r}",
    )
    fallback = values["fallback_maneuver"]
    _require(
        fallback in FALLBACK_CHOICES,
        "fallback_maneuver",
        f"must be one of {', '.join(FALLBACK_CHOICES)}, got {fallback!r}",
    )
    core = core_config_from_values(values)
    budget = core.search.time_budget_s
    _require(
        budget < 1.0 / rate,
        f"{CORE_PREFIX}search.time_budget_s",
        f"must be less than the planning period 1/planning_rate_hz = {1.0 / rate:.3g} s, got "
        f"{budget:g} s",
    )
    supervisor = supervisor_config_from_values(values)
    depth = int(values["debug.tree_max_depth"])
    _require(0 <= depth <= 100, "debug.tree_max_depth", f"must be in [0, 100], got {depth}")
    return PlanningSettings(
        name,
        rate,
        stale,
        Maneuver[fallback],
        str(values["objects_namespace"]),
        bool(values["log_decisions"]),
        core,
        bool(values[SUPERVISOR_ENABLED]),
        supervisor,
        bool(values["debug.dump_tree"]),
        depth,
        input_checks_from_values(values),
    )


def input_checks_from_values(values: Mapping[str, Any]) -> InputChecks:
    """Validated input checks from the ``input.*`` parameters (raises :class:`ParamsError`)."""
    fields = {
        f.name: values.get(f"{INPUT_PREFIX}{f.name}") for f in dataclasses.fields(InputChecks)
    }
    try:
        return InputChecks(**{k: v for k, v in fields.items() if v is not None})
    except (ConfigError, TypeError) as exc:
        raise ParamsError(str(exc)) from exc


def nested_values(
    values: Mapping[str, Any], prefix: str, skip: tuple[str, ...] = ()
) -> dict[str, Any]:
    """The ``prefix.a.b`` parameters as nested mappings ``{a: {b: value}}`` (keys in ``skip`` left
    out)."""
    nested: dict[str, Any] = {}
    for key, value in values.items():
        if not key.startswith(prefix) or key in skip:
            continue
        node = nested
        parts = key[len(prefix) :].split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return nested


def supervisor_config_from_values(values: Mapping[str, Any]) -> SupervisorConfig:
    """The core's SupervisorConfig from the ``supervisor.*`` values (the core validates; errors
    name the key)."""
    nested = nested_values(values, SUPERVISOR_PREFIX, skip=(SUPERVISOR_ENABLED,))
    try:
        return config_from_dict(SupervisorConfig, nested, prefix=SUPERVISOR_PREFIX)
    except ConfigError as exc:
        message = str(exc)
        if message.startswith(
            GATE_MESSAGE_PREFIX
        ):  # the gate's own checks say "safety_gate.<field>"
            message = f"{SUPERVISOR_PREFIX}gate{message[len(GATE_MESSAGE_PREFIX) :]}"
        elif not message.startswith(SUPERVISOR_PREFIX):
            message = f"{SUPERVISOR_PREFIX}{message}"
        raise ParamsError(message) from exc


def core_config_from_values(values: Mapping[str, Any]) -> PlannerConfig:
    """The core's PlannerConfig from the ``core.*`` values over the node's defaults (the
    vehicle profile), so a parameter file gives the configuration the node would run; the
    core validates."""
    nested = _merged(config_to_dict(vehicle_config()), nested_values(values, CORE_PREFIX))
    try:
        return config_from_dict(PlannerConfig, nested)
    except ConfigError as exc:
        raise ParamsError(f"{CORE_PREFIX}{exc}") from exc


def _merged(base: dict[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` laid over it, nested mappings merged key by key."""
    out = dict(base)
    for key, value in overrides.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), dict):
            out[key] = _merged(out[key], value)
        else:
            out[key] = value
    return out


def road_frame_from_values(
    values: Mapping[str, Any], scenario_frame: RoadFrame | None = None
) -> RoadFrame:
    """The road frame: the straight frame of ``road_frame.*``, or ``scenario_frame`` (the
    frame of a scenario's ``geometry`` section) placed in the world by ``road_frame.*``.

    Placing moves the scenario's line rigidly: rotated by ``road_frame.heading_rad``, then
    shifted by ``road_frame.origin_*``; the defaults (0, 0, 0) leave it where the file puts it.
    """
    frame_id = str(values["road_frame.frame_id"])
    _require(bool(frame_id), "road_frame.frame_id", "must not be empty")
    numbers = {
        k: float(values[f"road_frame.{k}"]) for k in ("origin_x_m", "origin_y_m", "heading_rad")
    }
    for key, number in numbers.items():
        _require(math.isfinite(number), f"road_frame.{key}", f"must be finite, got {number!r}")
    x_m, y_m, heading_rad = numbers["origin_x_m"], numbers["origin_y_m"], numbers["heading_rad"]
    if scenario_frame is None:
        return StraightRoadFrame(x_m, y_m, heading_rad, frame_id)
    return scenario_frame.placed(x_m, y_m, heading_rad, frame_id)


def road_source_from_values(values: Mapping[str, Any], explicitly_set: Iterable[str]) -> str:
    """The road source in force: ``road.source``, or the one its '' default infers."""
    source = str(values.get(ROAD_SOURCE, "") or "").strip()
    _require(
        source in ROAD_SOURCES,
        ROAD_SOURCE,
        f"must be one of {', '.join(repr(c) for c in ROAD_SOURCES)}, got {source!r}",
    )
    if source:
        return source
    if str(values["scenario"]).strip():
        return "scenario"
    if str(values.get(MAP_PATH, "") or "").strip():
        return "map"
    if any(_is_road_parameter(k) for k in explicitly_set):
        return "parameters"
    return ROAD_SOURCE_NONE


def _is_road_parameter(name: str) -> bool:
    """A road.* / mission.* key of the parameters source."""
    return name.startswith(("road.", "mission.")) and name != ROAD_SOURCE and name not in MAP_KEYS


def road_settings_from_values(
    values: Mapping[str, Any], explicitly_set: Iterable[str] = ()
) -> RoadSettings | None:
    """Road, mission and frame from the road source; None when there is no road.

    A scenario gives the frame too (its ``geometry``: straight, arc, S-curve...), placed by
    ``road_frame.*``. ``explicitly_set`` are the names given in params files / overrides:
    giving road.* or mission.* together with a scenario is an error, since one of them
    would be ignored.
    """
    explicitly_set = set(explicitly_set)
    source = road_source_from_values(values, explicitly_set)
    if source == ROAD_SOURCE_NONE:
        return None
    scenario = str(values["scenario"]).strip()
    if source == "scenario":
        _require(bool(scenario), "scenario", "must name a scenario when road.source is scenario")
        conflicting = sorted(k for k in explicitly_set if _is_road_parameter(k))
        _require(
            not conflicting,
            conflicting[0] if conflicting else "scenario",
            f"is set together with scenario {scenario!r}; set scenario:='' to use road.* and "
            f"mission.*",
        )
        try:
            loaded = load_scenario(scenario)
            instance = loaded.nominal()
        except ConfigError as exc:
            raise ParamsError(f"scenario: {exc}") from exc
        return RoadSettings(
            road_frame_from_values(values, instance.frame),
            instance.road,
            instance.mission,
            f"scenario {loaded.name} ({loaded.source})",
        )
    _require(not scenario, "scenario", f"is set together with road.source {source}")
    if source in ("map", "topic"):
        raise ParamsError(f"{ROAD_SOURCE}: {source} roads are built by the node's road source")
    frame = road_frame_from_values(values)
    road = road_from_values(values)
    mission = mission_from_values(values, road)
    return RoadSettings(frame, road, mission, "parameters")


def _array(values: Mapping[str, Any], key: str) -> list[Any]:
    value = values.get(key)
    return [] if value is None else list(value)


def road_from_values(values: Mapping[str, Any]) -> Road:
    """The road from ``road.*`` (arrays with one entry per lane / per exit)."""
    widths = _array(values, "road.lane_widths_m")
    _require(len(widths) > 0, "road.lane_widths_m", "needs at least one lane")
    lane_keys = ("road.lane_speed_limits_mps", "road.lane_start_s_m", "road.lane_end_s_m")
    for key in lane_keys:
        _require(
            len(_array(values, key)) == len(widths),
            key,
            f"needs one entry per lane ({len(widths)}), got {len(_array(values, key))}",
        )
    limits, starts, ends = (_array(values, k) for k in lane_keys)
    exit_keys = (
        "road.exit_from_lanes",
        "road.exit_diverge_start_s_m",
        "road.exit_diverge_end_s_m",
    )
    n_exits = len(_array(values, exit_keys[0]))
    for key in exit_keys[1:]:
        _require(len(_array(values, key)) == n_exits, key, f"needs one entry per exit ({n_exits})")
    names = _array(values, "road.exit_names") or [f"exit{i}" for i in range(n_exits)]
    _require(len(names) == n_exits, "road.exit_names", f"needs one entry per exit ({n_exits})")
    try:
        lanes = tuple(
            Lane(float(w), float(v), float(a), float(b))
            for w, v, a, b in zip(widths, limits, starts, ends)
        )
        exits = tuple(
            ExitRamp(int(lane), float(a), float(b), str(n))
            for lane, a, b, n in zip(
                _array(values, exit_keys[0]),
                _array(values, exit_keys[1]),
                _array(values, exit_keys[2]),
                names,
            )
        )
        intersection = None
        if values["road.intersection.enabled"]:
            intersection = Intersection(
                float(values["road.intersection.stop_line_s_m"]),
                int(values["road.intersection.left_turn_lane"]),
                str(values["road.intersection.name"]),
            )
        return Road(lanes, exits, intersection)
    except ConfigError as exc:
        raise ParamsError(f"road: {exc}") from exc


def mission_from_values(values: Mapping[str, Any], road: Road) -> Mission:
    """The mission from ``mission.*``, checked against the road."""
    data = {
        "kind": values["mission.kind"],
        "exit": int(values["mission.exit_index"]),
        "window_m": float(values["mission.window_m"]),
    }
    try:
        mission = mission_from_dict(data, road)
        mission.validate(road)
    except ConfigError as exc:
        raise ParamsError(
            str(exc) if str(exc).startswith("mission") else f"mission: {exc}"
        ) from exc
    return mission


# --- declaring on a node (rclpy) ------------------------------------------------------------


def _ros_types() -> dict[str, Any]:
    from rclpy.parameter import Parameter

    t = Parameter.Type
    return {
        "bool": t.BOOL,
        "integer": t.INTEGER,
        "double": t.DOUBLE,
        "string": t.STRING,
        "double_array": t.DOUBLE_ARRAY,
        "integer_array": t.INTEGER_ARRAY,
        "string_array": t.STRING_ARRAY,
    }


def descriptor_for(spec: ParamSpec) -> Any:
    """The ParameterDescriptor of a spec: description, type, range, choices, read-only."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    ros_type = _ros_types()[spec.kind]
    descriptor = ParameterDescriptor(
        name=spec.name, type=ros_type.value, description=spec.description, read_only=spec.read_only
    )
    if spec.choices:
        descriptor.additional_constraints = f"one of: {', '.join(spec.choices)}"
    if spec.min_value is not None and spec.max_value is not None:
        if spec.kind == "integer":
            descriptor.integer_range = [
                IntegerRange(from_value=int(spec.min_value), to_value=int(spec.max_value), step=1)
            ]
        elif spec.kind == "double":
            descriptor.floating_point_range = [
                FloatingPointRange(
                    from_value=float(spec.min_value), to_value=float(spec.max_value), step=0.0
                )
            ]
    return descriptor


def declare_specs(node: Any, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Declare every spec on ``node``; returns the values. Wrong types / ranges raise
    ParamsError."""
    from rclpy.exceptions import (
        InvalidParameterTypeException,
        InvalidParameterValueException,
        ParameterUninitializedException,
    )

    types = _ros_types()
    values: dict[str, Any] = {}
    for spec in specs:
        default = types[spec.kind] if spec.default is None else spec.default
        try:
            node.declare_parameter(spec.name, default, descriptor_for(spec))
        except InvalidParameterTypeException as exc:
            hint = " (write it with a decimal point, e.g. 5.0)" if spec.kind == "double" else ""
            raise ParamsError(
                f"{spec.name}: wrong type, expected {spec.kind}{hint} ({exc})"
            ) from exc
        except InvalidParameterValueException as exc:
            raise ParamsError(f"{spec.name}: invalid value ({exc})") from exc
        try:
            values[spec.name] = node.get_parameter(spec.name).value
        except ParameterUninitializedException:
            values[spec.name] = None  # an array given as [] in YAML, or never given: empty
    return values


def explicit_parameter_names(node: Any) -> set[str]:
    """Names given to this node by params files and ``-p`` overrides."""
    overrides = getattr(
        node, "_parameter_overrides", None
    )  # rclpy keeps them here (Humble..Jazzy)
    return set(overrides) if overrides else set()


def unknown_parameters(node: Any) -> list[str]:
    """Given parameters (params files, ``-p``) that the node does not declare, sorted.

    ``qos_overrides.*`` keys are the QoS overrides rclpy reads itself; they count as known.
    """
    return sorted(
        name
        for name in explicit_parameter_names(node)
        if not node.has_parameter(name) and not name.startswith(QOS_OVERRIDES_PREFIX)
    )


def describe_unknown(name: str, known: Iterable[str]) -> str:
    """``"core.search.node_budgt (did you mean core.search.node_budget?)"``."""
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.8)
    return f"{name} (did you mean {match[0]}?)" if match else name


def check_unknown_parameters(node: Any, specs: Iterable[ParamSpec], strict: bool) -> None:
    """Warn about given parameters the node does not declare (``strict``: raise ParamsError).

    Stack-wide ``/**`` params files carry other nodes' keys, so by default they are logged
    and ignored; a close match to a declared name is suggested (a likely typo).
    """
    known = [spec.name for spec in specs]
    unknown = [describe_unknown(name, known) for name in unknown_parameters(node)]
    if unknown and strict:
        raise ParamsError(
            f"{unknown[0]}: unknown parameter (not declared by {node.get_name()}; "
            f"see docs/ros_interface.md for the list; {STRICT_PARAMETERS} is true)"
        )
    if unknown:
        node.get_logger().warning(
            f"ignoring {len(unknown)} parameter(s) this node does not declare: "
            f"{', '.join(unknown)}"
        )
