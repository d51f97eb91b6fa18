"""Fault campaign against a live planner node: ``python -m cormcts_ros.faults``.

Starts ``planner_node`` with the vehicle profile (10 Hz, ``config/planner.yaml``,
``scenario:=open_road``) as its own process on a private ROS domain with LOCALHOST
discovery, and feeds it from this process (ego odometry and a six-object list at 20 Hz,
sensor-data QoS; the object list reliable, with the planner's subscription overridden to
reliable by ``qos_overrides``, since the 10,000-object case's 2.5 MB lists are otherwise
lost to dropped fragments) while it listens to ``planner/maneuver_values`` and ``/diagnostics``.
Each case: warm up (planning OK on good input), read the planner's VmRSS, apply the fault
for ``--seconds``, remove it, wait until planning is OK again, read VmRSS again. The input
cases share one planner process; ``no_clock`` and ``clock_jump_back`` share a
``use_sim_time`` process (this process publishes ``/clock``), and ``shared_params`` and
``qos_override`` start their own. Cases run in the order of :data:`CASE_NAMES`.

Per case it reports: survived (the process still runs and planned OK again after the
fault), the levels seen during the fault (worst and most frequent, on ``/diagnostics``
and in the values JSON), fallback cycles, the node's own ``latency_ms`` (p50, max), VmRSS
before and after [KiB], whether the node did what docs/ros_interface.md says (and if not,
why), and the problem the node reported. ``--json`` prints one JSON object (rows, the
command line, the machine); otherwise a Markdown table. Exit code 0 when every case
survived.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from cormcts_ros.planner import Agent, EgoState, StraightRoadFrame
from cormcts_ros.ros import env as ros_env
from cormcts_ros.tools.object_flood import FloodPublisher, stamp_offsets
from cormcts_ros.tools.soak_ros import rss_kib
from msg_adapters import Level, ego_to_odometry, encode_objects, time_from_ns

DEFAULT_SECONDS = 5.0  # [s] each fault lasts this long
FEED_PERIOD_S = 0.05  # [s] ego odometry and object lists at 20 Hz
CLOCK_PERIOD_S = 0.02  # [s] /clock at 50 Hz, real-time factor 1, in the sim-time cases
SPIN_TIMEOUT_S = 0.02  # [s] longest wait of one executor step
PLANNING_RATE_HZ = 10.0  # [Hz] the vehicle profile's planning rate
STARTUP_DEADLINE_S = 60.0  # [s] process start, the compiled planner's warm-up, DDS discovery
WARMUP_DEADLINE_S = 20.0  # [s] a running node plans OK this soon on good input
RECOVERY_DEADLINE_S = 20.0  # [s] planning must be OK again this soon after the fault
DRAIN_S = 0.5  # [s] messages of a stopped planner still arrive this long after it exited
OK_STREAK = 3  # [-] this many consecutive OK, planned cycles: the node is planning
FAULT_SETTLE_S = 0.5  # [s] cycles this soon after the fault starts are not counted (in transit)
MIN_RATE_FRACTION = 0.8  # [-] fewer cycles than this share of the planning rate: rate not held
NOTE_CHARS = 160  # [-] notes are cut to this length in the table

SIM_START_NS = 1_000_000_000_000  # [ns] the simulated clock starts at 1000 s
NS_PER_S = 1_000_000_000  # [ns/s]
STALE_OFFSET_NS = -2 * NS_PER_S  # [ns] stale_stamps: 2 s old
FUTURE_OFFSET_NS = 3600 * NS_PER_S  # [ns] future_stamps: 1 h ahead
OUT_OF_ORDER_NS = NS_PER_S  # [ns] out_of_order: every other message this far in the past
CLOCK_JUMP_NS = 20 * NS_PER_S  # [ns] clock_jump_back: the jump
EGO_REVERSE_MPS = -20.0  # [m/s]
EGO_JUMP_M = 80.0  # [m] ego_jump: the localization jumps this far and back
EGO_JUMP_PERIOD_S = 1.0  # [s] ... this often
ABSURD_SIZE_M = 1.0e6  # [m] a 1e6 x 1e6 m object
ABSURD_SPEED_MPS = 1.0e6  # [m/s]
ABSURD_X_M = 1.0e300  # [m]
WRONG_FRAME = "odom"
FLOOD_OBJECTS = 10_000  # [-] objects per list in objects_10000
FLOOD_RATE_HZ = 10.0  # [Hz]
BURST_SLICE_S = 0.01  # [s] the burst publishes this long between two executor steps
LATE_SUBSCRIBER_WAIT_S = 10.0  # [s] qos_override: the latched subscriber is served this soon
ONE_CLOCK_TOLERANCE_NS = 2 * 1_000_000_000  # [ns] the JSON stamp_ns is this close to /clock

REPO_CONFIG = Path(__file__).resolve().parents[2] / "config"
VEHICLE_PARAMS = "planner.yaml"
# object lists are published reliable and the planner's subscription is overridden to match:
# a 10,000-object list is 2.5 MB, and best effort loses most of them to dropped fragments
RELIABLE_OBJECTS_OVERRIDE = "qos_overrides./perception/objects.subscription.reliability:=reliable"
DIAGNOSTIC_NAME = "cormcts_ros: planner"
OUT_OF_ORDER_KEY = "out_of_order_dropped_total"  # the /diagnostics counter of out-of-order inputs
FRAME = StraightRoadFrame()  # frame "map", the vehicle profile's road frame
EGO = EgoState(0.0, 0.0, 20.0 / 3.6)  # open_road: lane 0, 20 km/h
AGENTS = (  # a plausible scene around the ego on the two-lane road
    Agent(1, 30.0, 0.0, 20.0 / 3.6),
    Agent(2, 60.0, 3.5, 8.0),
    Agent(3, 90.0, 0.0, 8.0),
    Agent(4, -30.0, 3.5, 8.0),
    Agent(5, 120.0, 3.5, 8.0),
    Agent(6, 150.0, 0.0, 8.0),
)
ABSURD_IDS = (101, 102, 103)  # the three absurd objects added to the scene
SHARED_PARAMS_YAML = """\
/**:
  ros__parameters:
    wheel_base: 2.79            # a shared vehicle-info file: other nodes' keys
    vehicle_height: 1.6
    max_steer_angle: 0.7
"""
QOS_PARAMS_YAML = """\
/**:
  ros__parameters:
    qos_overrides./planner/maneuver.publisher.durability: transient_local
"""

# planner process profiles: extra arguments after the vehicle profile
PROFILES: dict[str, tuple[str, ...]] = {
    "vehicle": (),
    "sim_time": ("-p", "use_sim_time:=true"),
    "shared_params": ("--params-file", "{shared_params}"),
    "qos_override": ("--params-file", "{qos_params}"),
}


def vehicle_params_path() -> Path:
    """The vehicle profile: the source tree's config, else the installed share directory."""
    local = REPO_CONFIG / VEHICLE_PARAMS
    if local.exists():
        return local
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("cormcts_ros")) / "config" / VEHICLE_PARAMS


# --- what the campaign hears -----------------------------------------------------------------


@dataclass
class Heard:
    """Planner outputs received here, with their arrival time (monotonic [s])."""

    values: list[tuple[float, dict[str, Any]]] = field(default_factory=list)
    diags: list[tuple[float, Level, str, dict[str, str]]] = field(default_factory=list)
    latched: list[str] = field(default_factory=list)


@dataclass
class Window:
    """What was heard between two instants."""

    values: list[dict[str, Any]]
    diags: list[tuple[Level, str, dict[str, str]]]
    duration_s: float

    @staticmethod
    def of(heard: Heard, start: float, end: float) -> "Window":
        return Window(
            [v for t, v in heard.values if start <= t <= end],
            [(lv, msg, kv) for t, lv, msg, kv in heard.diags if start <= t <= end],
            max(0.0, end - start),
        )


class SimClock:
    """The simulated clock this process publishes on /clock (sim-time cases)."""

    def __init__(self) -> None:
        self.now_ns = SIM_START_NS
        self.running = False  # publishing and advancing at real time
        self._last = time.monotonic_ns()

    def advance(self) -> None:
        now = time.monotonic_ns()
        if self.running:
            self.now_ns += now - self._last
        self._last = now


class Feeder:
    """Ego odometry and the object list at 20 Hz, with what the current case spoils."""

    def __init__(self, node: Any, sim: SimClock) -> None:
        from nav_msgs.msg import Odometry
        from visualization_msgs.msg import MarkerArray

        from cormcts_ros.ros import topics

        self.node, self.sim = node, sim
        self.use_sim_time = False
        self.ego_pub = node.create_publisher(
            Odometry, topics.EGO_ODOMETRY_TOPIC, topics.SENSOR_QOS
        )
        self.objects_pub = node.create_publisher(
            MarkerArray, topics.OBJECTS_TOPIC, reliable_objects_qos()
        )
        self.reset()
        node.create_timer(FEED_PERIOD_S, self.publish)

    def reset(self) -> None:
        """Good input: the base scene, stamped now."""
        self.feeding = True
        self.sent = 0
        self.scene: Callable[[], tuple[EgoState, tuple[Agent, ...]]] = lambda: (EGO, AGENTS)
        self.stamp: Callable[[int, int], int] = lambda now_ns, index: now_ns
        self.spoil: Callable[[Any], None] | None = None

    def now_ns(self) -> int:
        """The time the feeder stamps with: the sim clock in sim-time cases, else ROS time."""
        return self.sim.now_ns if self.use_sim_time else self.node.get_clock().now().nanoseconds

    def publish(self) -> None:
        if not self.feeding:
            return
        stamp = time_from_ns(self.stamp(self.now_ns(), self.sent))
        ego, agents = self.scene()
        objects = encode_objects(list(agents), FRAME, stamp)
        if self.spoil is not None:
            self.spoil(objects)
        self.ego_pub.publish(ego_to_odometry(ego, FRAME, stamp))
        self.objects_pub.publish(objects)
        self.sent += 1


class Burst:
    """Ego odometry and pre-serialized object lists as fast as this process can publish."""

    def __init__(self, feeder: Feeder) -> None:
        self.feeder = feeder
        data, starts = stamp_offsets(list(AGENTS), FRAME)
        self._buffer = np.frombuffer(bytearray(data), np.uint8).copy()
        self._index = (starts[:, None] + np.arange(8)).ravel()
        self._count = starts.size
        self._ego = ego_to_odometry(EGO, FRAME, time_from_ns(0))
        self.sent = 0
        self.started = time.monotonic()

    def pump(self) -> None:
        """Publish for one slice (the executor runs between slices)."""
        end = time.perf_counter() + BURST_SLICE_S
        while time.perf_counter() < end:
            now_ns = self.feeder.now_ns()
            self._ego.header.stamp = time_from_ns(now_ns)
            stamp = np.array([now_ns // NS_PER_S, now_ns % NS_PER_S], "<u4").view(np.uint8)
            self._buffer[self._index] = np.tile(stamp, self._count)
            self.feeder.ego_pub.publish(self._ego)
            self.feeder.objects_pub.publish(self._buffer.tobytes())
            self.sent += 1

    def rate_hz(self) -> float:
        return self.sent / max(1e-9, time.monotonic() - self.started)


# --- the planner process -----------------------------------------------------------------------


@dataclass
class PlannerProcess:
    """One planner_node process of a profile, its output in a log file."""

    profile: str
    argv: list[str]
    log_path: Path
    popen: subprocess.Popen[bytes]
    started: float  # monotonic [s]

    def running(self) -> bool:
        return self.popen.poll() is None

    def rss_kib(self) -> int | None:
        return rss_kib(self.popen.pid) if self.running() else None

    def log(self) -> str:
        return self.log_path.read_text(encoding="utf-8", errors="replace")


def planner_argv(profile: str, files: dict[str, str]) -> list[str]:
    """The command line of the planner in ``profile`` (vehicle profile + the profile's extra)."""
    command = ros_env.node_command("planner_node", "cormcts_ros.ros.planner_node")
    extra = [arg.format(**files) for arg in PROFILES[profile]]
    return command + [
        "--ros-args",
        "--params-file",
        str(vehicle_params_path()),
        *extra,
        "-p",
        "scenario:=open_road",
        "-p",
        "log_decisions:=false",
        "-p",
        RELIABLE_OBJECTS_OVERRIDE,
    ]


def reliable_objects_qos() -> Any:
    """The sensor-data profile, reliable (large object lists survive lost fragments)."""
    import copy

    from rclpy.qos import ReliabilityPolicy

    from cormcts_ros.ros import topics

    qos = copy.copy(topics.SENSOR_QOS)
    qos.reliability = ReliabilityPolicy.RELIABLE
    return qos


# --- the rig: this process's node, feeder, listeners, executor -----------------------------------


class Rig:
    """The campaign's ROS side: one node (feeder, listeners, /clock), its executor, the planner."""

    def __init__(self, domain_id: int, log_dir: Path) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock
        from std_msgs.msg import String

        from cormcts_ros.ros import topics

        self.domain_id, self.log_dir = domain_id, log_dir
        self.env = ros_env.ros_child_env(domain_id)
        self.files = {
            "shared_params": str(_write(log_dir / "shared_params.yaml", SHARED_PARAMS_YAML)),
            "qos_params": str(_write(log_dir / "qos_override.yaml", QOS_PARAMS_YAML)),
        }
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("cormcts_faults", context=self.context)
        self.heard = Heard()
        self.sim = SimClock()
        self.feeder = Feeder(self.node, self.sim)
        self.pumps: list[Callable[[], None]] = []
        self.planner: PlannerProcess | None = None
        self.starts = 0
        self.warm_values: dict[str, Any] = {}  # the last warm-up cycle's values
        self.warm_sim_ns = SIM_START_NS  # the sim clock then
        self.burst: Burst | None = None
        self.flood: tuple[Any, FloodPublisher] | None = None  # (its node, the publisher)
        self.latched_sub: Any = None
        self._clock_msg = Clock
        self._clock_pub = self.node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        self.node.create_timer(CLOCK_PERIOD_S, self._tick_clock)
        self.node.create_subscription(
            String, topics.VALUES_TOPIC, self._on_values, topics.DECISION_QOS
        )
        self.node.create_subscription(
            DiagnosticArray, topics.DIAGNOSTICS_TOPIC, self._on_diagnostics, topics.DIAGNOSTICS_QOS
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def _tick_clock(self) -> None:
        self.sim.advance()
        if self.sim.running:
            msg = self._clock_msg()
            msg.clock = time_from_ns(self.sim.now_ns)
            self._clock_pub.publish(msg)

    def _on_values(self, msg: Any) -> None:
        self.heard.values.append((time.monotonic(), json.loads(msg.data)))

    def _on_diagnostics(self, msg: Any) -> None:
        from msg_adapters import status_level, status_values

        for status in msg.status:
            if status.name == DIAGNOSTIC_NAME:
                entry = (status_level(status), status.message, status_values(status))
                self.heard.diags.append((time.monotonic(), *entry))

    # --- waiting ---------------------------------------------------------------------------

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Spin (and run the pumps) until ``predicate()`` holds or ``timeout_s`` passes."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.0 if self.pumps else SPIN_TIMEOUT_S)
            for pump in self.pumps:
                pump()
        return predicate()

    def wait_planning(self, since: float, timeout_s: float) -> float | None:
        """Wait for OK_STREAK consecutive OK, planned cycles heard after ``since``; returns
        when the first of them arrived (None: not within ``timeout_s``, or the planner died)."""
        values = self.heard.values
        streak: list[float] = []  # arrival times of the current run of OK, planned cycles
        seen = [0]  # values looked at so far

        def planning() -> bool:
            while seen[0] < len(values) and len(streak) < OK_STREAK:
                t, v = values[seen[0]]
                seen[0] += 1
                if t >= since:
                    streak[:] = streak + [t] if v["level"] == "OK" and not v["fallback"] else []
            return len(streak) >= OK_STREAK or not self.planner_running()

        self.spin_until(planning, timeout_s)
        return streak[0] if len(streak) >= OK_STREAK else None

    def planner_running(self) -> bool:
        return self.planner is not None and self.planner.running()

    # --- the planner -------------------------------------------------------------------------

    def ensure_planner(self, profile: str, fresh: bool = False) -> bool:
        """A running planner of ``profile`` (restarted when another profile runs, when it died,
        or ``fresh``); True when it was just started."""
        p = self.planner
        if p is not None and p.profile == profile and p.running() and not fresh:
            return False
        self.stop_planner()
        self.sim.running = False
        self.feeder.use_sim_time = profile == "sim_time"
        argv = planner_argv(profile, self.files)
        log_path = self.log_dir / f"planner-{self.starts}-{profile}.log"
        self.starts += 1
        popen = ros_env.start_logged(argv, self.env, log_path, new_session=True)
        self.planner = PlannerProcess(profile, argv, log_path, popen, time.monotonic())
        return True

    def stop_planner(self) -> None:
        """Stop the planner and take in what it sent before it exited (so that none of it is
        taken for the next process's output)."""
        if self.planner is not None and self.planner.running():
            ros_env.stop_processes([self.planner.popen])
            self.spin_until(lambda: False, DRAIN_S)

    def close(self) -> None:
        import rclpy

        self.stop_planner()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


# --- the cases ------------------------------------------------------------------------------


@dataclass(frozen=True)
class Expect:
    """What docs/ros_interface.md says the node does during the fault."""

    worst: tuple[str, ...]  # acceptable worst values-JSON levels ("" = no cycle at all)
    fallback: str  # "none": no fallback cycle; "all": every cycle falls back

    def describe(self) -> str:
        if self.worst == ("",):
            return "no cycle"
        what = "planned" if self.fallback == "none" else "fallback"
        return f"{'/'.join(self.worst)}, {what}"


OK_PLANNED = Expect(("OK",), "none")
WARN_PLANNED = Expect(("WARN",), "none")
ERROR_FALLBACK = Expect(("ERROR",), "all")
NO_CYCLE = Expect(("",), "none")

Action = Callable[[Rig], None]
Check = Callable[[Rig, Window], str | None]  # a deviation from what is expected, or None
Describe = Callable[[Rig, Window], str]  # what the case saw beyond the node's problems


def _nothing(rig: Rig) -> None:
    return None


def _no_check(rig: Rig, window: Window) -> str | None:
    return None


def _no_description(rig: Rig, window: Window) -> str:
    return ""


@dataclass(frozen=True)
class Case:
    """One fault: how to apply and remove it, and what the node should do meanwhile."""

    name: str
    profile: str
    expect: Expect
    apply: Action
    remove: Action = _nothing
    prepare: Action = _nothing  # before the warm-up (e.g. start the sim clock)
    check: Check = _no_check
    describe: Describe = _no_description
    fresh: bool = False  # needs a planner process of its own that saw nothing before
    warm_up_planning: bool = True  # False: the fault is there from the process start


def _reset_feed(rig: Rig) -> None:
    rig.feeder.reset()


def _markers_by_id(msg: Any) -> dict[int, Any]:
    return {m.id: m for m in msg.markers[1:]}


def _spoil_duplicate_id(msg: Any) -> None:
    _markers_by_id(msg)[2].id = 1


def _spoil_wrong_frame(msg: Any) -> None:
    _markers_by_id(msg)[2].header.frame_id = WRONG_FRAME


def _spoil_absurd(msg: Any) -> None:
    markers = _markers_by_id(msg)
    size, speed, far = (markers[i] for i in ABSURD_IDS)
    size.scale.x = size.scale.y = ABSURD_SIZE_M
    speed.points[0].x = ABSURD_SPEED_MPS
    far.pose.position.x = ABSURD_X_M


def _spoil_all(msg: Any) -> None:
    """Every object bad, each in one of three ways (frame, NaN, size)."""
    for k, marker in enumerate(msg.markers[1:]):
        if k % 3 == 0:
            marker.header.frame_id = WRONG_FRAME
        elif k % 3 == 1:
            marker.pose.position.y = float("nan")
        else:
            marker.scale.x = ABSURD_SIZE_M


def _absurd_scene() -> tuple[EgoState, tuple[Agent, ...]]:
    extra = tuple(Agent(i, 200.0 + 20.0 * k, 0.0, 8.0) for k, i in enumerate(ABSURD_IDS))
    return EGO, AGENTS + extra


def _spoiling(spoil: Callable[[Any], None], scene: Callable[[], Any] | None = None) -> Action:
    def apply(rig: Rig) -> None:
        rig.feeder.spoil = spoil
        if scene is not None:
            rig.feeder.scene = scene

    return apply


def _ego_reverse(rig: Rig) -> None:
    reverse = EgoState(EGO.s_m, EGO.d_m, EGO_REVERSE_MPS)
    rig.feeder.scene = lambda: (reverse, AGENTS)


def _ego_jump(rig: Rig) -> None:
    """The ego (and the scene with it) jumps EGO_JUMP_M ahead and back every period."""
    start = time.monotonic()

    def scene() -> tuple[EgoState, tuple[Agent, ...]]:
        shift = EGO_JUMP_M * (int((time.monotonic() - start) / EGO_JUMP_PERIOD_S + 1) % 2)
        ego = EgoState(EGO.s_m + shift, EGO.d_m, EGO.speed_mps)
        return ego, tuple(Agent(a.agent_id, a.s_m + shift, a.d_m, a.speed_mps) for a in AGENTS)

    rig.feeder.scene = scene


def _stamped(offset_ns: int) -> Action:
    def apply(rig: Rig) -> None:
        rig.feeder.stamp = lambda now_ns, index: now_ns + offset_ns

    return apply


def _zero_stamps(rig: Rig) -> None:
    rig.feeder.stamp = lambda now_ns, index: 0


def _out_of_order(rig: Rig) -> None:
    rig.feeder.stamp = lambda now_ns, index: now_ns - (OUT_OF_ORDER_NS if index % 2 else 0)


def _start_burst(rig: Rig) -> None:
    rig.burst = Burst(rig.feeder)
    rig.pumps.append(rig.burst.pump)


def _stop_burst(rig: Rig) -> None:
    rig.pumps.clear()


def _prepare_flood(rig: Rig) -> None:
    """Build the 10,000-object list now (seconds of encoding), not inside the fault."""
    from rclpy.node import Node

    node = Node("cormcts_faults_flood", context=rig.context)
    rig.flood = (node, FloodPublisher(node, FLOOD_OBJECTS, FLOOD_RATE_HZ, reliable=True))


def _start_flood(rig: Rig) -> None:
    assert rig.flood is not None
    rig.feeder.feeding = False  # the flood publishes ego and objects
    rig.executor.add_node(rig.flood[0])


def _stop_flood(rig: Rig) -> None:
    assert rig.flood is not None
    node, _ = rig.flood
    rig.executor.remove_node(node)
    node.destroy_node()
    rig.flood = None
    rig.feeder.reset()


def _start_sim_clock(rig: Rig) -> None:
    rig.sim.running = True


def _jump_clock_back(rig: Rig) -> None:
    rig.feeder.feeding = False
    rig.sim.now_ns -= CLOCK_JUMP_NS


def _late_latched_subscriber(rig: Rig) -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from cormcts_ros.ros import topics

    qos = QoSProfile(
        depth=1,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )
    rig.latched_sub = rig.node.create_subscription(
        String, topics.MANEUVER_TOPIC, lambda m: rig.heard.latched.append(m.data), qos
    )
    rig.spin_until(lambda: bool(rig.heard.latched), LATE_SUBSCRIBER_WAIT_S)


def _drop_latched_subscriber(rig: Rig) -> None:
    rig.node.destroy_subscription(rig.latched_sub)
    rig.latched_sub = None


# --- case checks and descriptions -------------------------------------------------------------


def _last_diag_value(window: Window, key: str) -> str | None:
    for _, _, values in reversed(window.diags):
        if key in values:
            return values[key]
    return None


def _dropped(reason: str) -> Check:
    def check(rig: Rig, window: Window) -> str | None:
        count = _last_diag_value(window, f"dropped_{reason}")
        return None if count and int(count) > 0 else f"no dropped_{reason} on /diagnostics"

    return check


def _never_accelerates(rig: Rig, window: Window) -> str | None:
    chosen = Counter(v["chosen"] for v in window.values)
    return "KEEP_LANE_ACCELERATE published" if chosen["KEEP_LANE_ACCELERATE"] else None


def _jump_seen(rig: Rig, window: Window) -> str | None:
    seen = any("position jumped" in p for v in window.values for p in v["problems"])
    return None if seen else "no position jump reported"


def _counter_delta(window: Window, key: str) -> int:
    """How much a /diagnostics counter (a total since startup) grew during the window."""
    counts = [int(kv[key]) for _, _, kv in window.diags if key in kv]
    return counts[-1] - counts[0] if counts else 0


def _out_of_order_counted(rig: Rig, window: Window) -> str | None:
    counted = _counter_delta(window, OUT_OF_ORDER_KEY) > 0
    return None if counted else "no out-of-order message counted"


def _out_of_order_note(rig: Rig, window: Window) -> str:
    return f"out-of-order dropped: {_counter_delta(window, OUT_OF_ORDER_KEY)}"


def _burst_note(rig: Rig, window: Window) -> str:
    burst = rig.burst
    return "" if burst is None else f"{burst.sent} messages per topic at {burst.rate_hz():.0f} Hz"


def _flood_seen(rig: Rig, window: Window) -> str | None:
    full = [v for v in window.values if v.get("objects_in_message") == FLOOD_OBJECTS]
    return None if full else f"no cycle saw the {FLOOD_OBJECTS}-object list"


def _flood_note(rig: Rig, window: Window) -> str:
    """How many of the lists sent the node planned on (the rest were lost on the way)."""
    full = [v for v in window.values if v.get("objects_in_message") == FLOOD_OBJECTS]
    if not full:
        return ""
    used = len({v["input_stamps_ns"]["objects"] for v in full})
    sent = round(window.duration_s * FLOOD_RATE_HZ)
    inputs_ms = statistics.median(v["inputs_ms"] for v in full)
    return (
        f"{used} of ~{sent} lists sent reached the planner; {full[0]['objects']} of "
        f"{FLOOD_OBJECTS} objects kept, inputs p50 {inputs_ms:.1f} ms"
    )


def _no_clock_reported(rig: Rig, window: Window) -> str | None:
    errors = [m for lv, m, _ in window.diags if lv is Level.ERROR and "no clock" in m]
    return None if errors else "no ERROR 'no clock' diagnostic"


def _one_clock(rig: Rig, window: Window) -> str | None:
    """The JSON stamp_ns is on the sim clock (checked on the warm-up cycles)."""
    stamp = rig.warm_values.get("stamp_ns")
    if stamp is None or abs(stamp - rig.warm_sim_ns) < ONE_CLOCK_TOLERANCE_NS:
        return None
    return f"stamp_ns {stamp / NS_PER_S:.1f} s is not on the sim clock"


def _ignored_keys_logged(rig: Rig, window: Window) -> str | None:
    log = rig.planner.log() if rig.planner else ""
    return None if "wheel_base" in _ignored_line(log) else "foreign keys not reported as ignored"


def _ignored_line(log: str) -> str:
    return next((line for line in log.splitlines() if "ignoring" in line), "")


def _ignored_note(rig: Rig, window: Window) -> str:
    line = _ignored_line(rig.planner.log() if rig.planner else "")
    return line[line.find("ignoring") :] if line else ""


def _latched_received(rig: Rig, window: Window) -> str | None:
    return None if rig.heard.latched else "the late transient-local subscriber got nothing"


def _latched_note(rig: Rig, window: Window) -> str:
    infos = rig.node.get_publishers_info_by_topic("/planner/maneuver")
    durability = infos[0].qos_profile.durability.name.lower() if infos else "?"
    return (
        f"late transient-local subscriber got {len(rig.heard.latched)} maneuvers; "
        f"publisher durability {durability}"
    )


CASES: tuple[Case, ...] = (
    Case(
        "duplicate_id",
        "vehicle",
        WARN_PLANNED,
        _spoiling(_spoil_duplicate_id),
        _reset_feed,
        check=_dropped("duplicate_id"),
    ),
    Case(
        "wrong_frame_object",
        "vehicle",
        WARN_PLANNED,
        _spoiling(_spoil_wrong_frame),
        _reset_feed,
        check=_dropped("wrong_frame"),
    ),
    Case(
        "absurd_object",
        "vehicle",
        WARN_PLANNED,
        _spoiling(_spoil_absurd, _absurd_scene),
        _reset_feed,
        check=_dropped("implausible_size"),
    ),
    Case("all_objects_bad", "vehicle", ERROR_FALLBACK, _spoiling(_spoil_all), _reset_feed),
    Case(
        "ego_reverse",
        "vehicle",
        ERROR_FALLBACK,
        _ego_reverse,
        _reset_feed,
        check=_never_accelerates,
    ),
    Case("ego_jump", "vehicle", WARN_PLANNED, _ego_jump, _reset_feed, check=_jump_seen),
    Case(
        "stale_stamps",
        "vehicle",
        ERROR_FALLBACK,
        _stamped(STALE_OFFSET_NS),
        _reset_feed,
        describe=_out_of_order_note,
    ),
    Case("future_stamps", "vehicle", ERROR_FALLBACK, _stamped(FUTURE_OFFSET_NS), _reset_feed),
    Case("zero_stamps", "vehicle", ERROR_FALLBACK, _zero_stamps, _reset_feed),
    Case(
        "out_of_order",
        "vehicle",
        OK_PLANNED,
        _out_of_order,
        _reset_feed,
        check=_out_of_order_counted,
        describe=_out_of_order_note,
    ),
    Case("burst", "vehicle", OK_PLANNED, _start_burst, _stop_burst, describe=_burst_note),
    Case(
        "objects_10000",
        "vehicle",
        OK_PLANNED,
        _start_flood,
        _stop_flood,
        prepare=_prepare_flood,
        check=_flood_seen,
        describe=_flood_note,
    ),
    Case(
        "no_clock",
        "sim_time",
        NO_CYCLE,
        _nothing,
        _start_sim_clock,
        check=_no_clock_reported,
        fresh=True,
        warm_up_planning=False,
    ),
    Case(
        "clock_jump_back",
        "sim_time",
        ERROR_FALLBACK,
        _jump_clock_back,
        _reset_feed,
        prepare=_start_sim_clock,
        check=_one_clock,
    ),
    Case(
        "shared_params",
        "shared_params",
        OK_PLANNED,
        _nothing,
        check=_ignored_keys_logged,
        describe=_ignored_note,
    ),
    Case(
        "qos_override",
        "qos_override",
        OK_PLANNED,
        _late_latched_subscriber,
        _drop_latched_subscriber,
        check=_latched_received,
        describe=_latched_note,
    ),
)
CASE_NAMES: tuple[str, ...] = tuple(c.name for c in CASES)


# --- one case ---------------------------------------------------------------------------------


@dataclass
class CaseRow:
    """The outcome of one case (the JSON row; the table shows most of it)."""

    case: str
    survived: bool
    as_expected: bool
    expected: str
    deviation: str  # why it was not as expected ("" when it was)
    diag_worst: str | None
    diag_most_frequent: str | None
    values_worst: str | None
    values_most_frequent: str | None
    values_levels: dict[str, int]
    cycles: int
    fallback_cycles: int
    latency_p50_ms: float | None
    latency_max_ms: float | None
    rss_before_kib: int | None
    rss_after_kib: int | None
    recovery_s: float | None  # [s] fault removed -> first OK planned cycle
    exit_code: int | None  # the planner's, when it had exited by itself
    note: str


def _levels(levels: list[str]) -> tuple[str | None, str | None]:
    """(worst, most frequent) of level names (None when empty)."""
    if not levels:
        return None, None
    worst = max(levels, key=lambda name: Level[name])
    return worst, Counter(levels).most_common(1)[0][0]


def _first_worst_problem(window: Window) -> str:
    """The first problem reported at the worst level of the fault (values, else diagnostics)."""
    worst, _ = _levels([v["level"] for v in window.values])
    for v in window.values:
        if v["level"] == worst and v["problems"]:
            return str(v["problems"][0])
    errors = [m for lv, m, _ in window.diags if lv is not Level.OK]
    return errors[0] if errors else ""


def _deviations(case: Case, window: Window, rig: Rig) -> list[str]:
    """How the node's behaviour during the fault differs from what the docs say."""
    values = window.values
    fallback = sum(1 for v in values if v["fallback"])
    worst, _ = _levels([v["level"] for v in values])
    found: list[str] = []
    if case.expect.worst == ("",):
        if values:
            found.append(f"{len(values)} cycles without a clock")
    else:
        if worst not in case.expect.worst:
            found.append(f"worst level {worst}, expected {'/'.join(case.expect.worst)}")
        if case.expect.fallback == "none" and fallback:
            found.append(f"{fallback} fallback cycles")
        if case.expect.fallback == "all" and fallback < len(values):
            found.append(f"{len(values) - fallback} cycles planned on the bad input")
        rate = len(values) / window.duration_s if window.duration_s else 0.0
        if rate < MIN_RATE_FRACTION * PLANNING_RATE_HZ:
            found.append(f"rate not held: {rate:.1f} cycles/s")
    extra = case.check(rig, window)
    return found + ([extra] if extra else [])


def _latency(values: list[dict[str, Any]]) -> tuple[float | None, float | None]:
    latency = [float(v["latency_ms"]) for v in values if v.get("latency_ms") is not None]
    if not latency:
        return None, None
    return round(statistics.median(latency), 2), round(max(latency), 2)


def _note(case: Case, rig: Rig, window: Window) -> str:
    if not window.duration_s:
        return ""
    seen = case.describe(rig, window)
    problem = _first_worst_problem(window)
    return "; ".join(part for part in (problem, seen) if part)


def _warm_up(case: Case, rig: Rig, started: bool) -> str:
    """Bring the planner to the state the fault starts from; returns a problem or ""."""
    deadline = STARTUP_DEADLINE_S if started else WARMUP_DEADLINE_S
    since = time.monotonic()
    if not case.warm_up_planning:  # the fault is there from the start: wait for the node
        if not rig.spin_until(lambda: any(t >= since for t, *_ in rig.heard.diags), deadline):
            return "the planner published no diagnostics"
        return ""
    if rig.wait_planning(since, deadline) is None:
        tail = [v["problems"] for _, v in rig.heard.values[-1:]]
        return f"no OK planning before the fault {tail}"
    rig.warm_values, rig.warm_sim_ns = rig.heard.values[-1][1], rig.sim.now_ns
    return ""


def _fault(case: Case, rig: Rig, seconds: float) -> tuple[Window, list[str], float | None]:
    """Apply the fault for ``seconds``, remove it, wait for planning: (the fault's window,
    deviations from the docs, recovery time [s] or None)."""
    case.apply(rig)
    fault_start = time.monotonic()
    rig.spin_until(lambda: not rig.planner_running(), seconds)
    fault_end = time.monotonic()
    window = Window.of(rig.heard, fault_start + FAULT_SETTLE_S, fault_end)
    deviations = _deviations(case, window, rig)
    case.remove(rig)
    ok_at = rig.wait_planning(fault_end, RECOVERY_DEADLINE_S)
    if ok_at is None:
        deviations.append(f"not planning OK {RECOVERY_DEADLINE_S:g} s after the fault")
        return window, deviations, None
    return window, deviations, round(ok_at - fault_end, 2)


def run_case(case: Case, rig: Rig, seconds: float) -> CaseRow:
    """Warm up, fault for ``seconds``, remove it, wait for planning; the row."""
    started = rig.ensure_planner(case.profile, case.fresh)
    case.prepare(rig)
    problem = _warm_up(case, rig, started)
    assert rig.planner is not None
    rss_before = rig.planner.rss_kib()
    window, deviations, recovery_s = Window([], [], 0.0), [problem], None
    if not problem:
        window, deviations, recovery_s = _fault(case, rig, seconds)
    running = rig.planner_running()
    if not running:
        deviations.append(f"the planner exited ({rig.planner.popen.returncode})")
    diag_worst, diag_mode = _levels([lv.name for lv, _, _ in window.diags])
    values_worst, values_mode = _levels([v["level"] for v in window.values])
    p50, peak = _latency(window.values)
    return CaseRow(
        case=case.name,
        survived=running and recovery_s is not None,
        as_expected=not deviations,
        expected=case.expect.describe(),
        deviation="; ".join(deviations),
        diag_worst=diag_worst,
        diag_most_frequent=diag_mode,
        values_worst=values_worst,
        values_most_frequent=values_mode,
        values_levels=dict(Counter(v["level"] for v in window.values)),
        cycles=len(window.values),
        fallback_cycles=sum(1 for v in window.values if v["fallback"]),
        latency_p50_ms=p50,
        latency_max_ms=peak,
        rss_before_kib=rss_before,
        rss_after_kib=rig.planner.rss_kib(),
        recovery_s=recovery_s,
        exit_code=None if running else rig.planner.popen.returncode,
        note=_note(case, rig, window),
    )


# --- the campaign -----------------------------------------------------------------------------


def machine_info() -> dict[str, Any]:
    """What the figures were measured on."""
    mem_kib = None
    for line in Path("/proc/meminfo").read_text(encoding="utf-8").splitlines():
        if line.startswith("MemTotal:"):
            mem_kib = int(line.split()[1])
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpus": os.cpu_count(),
        "mem_total_kib": mem_kib,
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }


def select_cases(names: Sequence[str] | None) -> list[Case]:
    """The cases named (all by default), in campaign order; ValueError on an unknown name."""
    if not names:
        return list(CASES)
    unknown = sorted(set(names) - set(CASE_NAMES))
    if unknown:
        raise ValueError(f"unknown case(s) {', '.join(unknown)}; known: {', '.join(CASE_NAMES)}")
    return [c for c in CASES if c.name in set(names)]


def run_campaign(
    names: Sequence[str] | None = None,
    seconds: float = DEFAULT_SECONDS,
    log_dir: Path | None = None,
    command: str = "",
) -> dict[str, Any]:
    """Run the cases against live planner processes; returns rows, machine and logs."""
    cases = select_cases(names)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = ros_env.DISCOVERY_RANGE  # this process too
    log_dir = log_dir or Path(tempfile.mkdtemp(prefix="cormcts_faults_"))
    log_dir.mkdir(parents=True, exist_ok=True)
    domain_id = ros_env.claim_domain_id()
    machine = machine_info()
    started = time.monotonic()
    rows: list[CaseRow] = []
    rig: Rig | None = None
    try:
        rig = Rig(domain_id, log_dir)
        for case in cases:
            rows.append(run_case(case, rig, seconds))
    finally:
        if rig is not None:
            rig.close()
        ros_env.release_domain_id(domain_id)
    machine["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    return {
        "command": command or f"run_campaign({list(names or [])}, {seconds:g})",
        "planner_command": planner_argv("vehicle", rig.files),  # + each profile's extra
        "seconds": seconds,
        "duration_s": round(time.monotonic() - started, 1),
        "machine": machine,
        "logs": str(log_dir),
        "rows": [asdict(r) for r in rows],
    }


# --- output -----------------------------------------------------------------------------------


def _cell(text: str) -> str:
    text = text.replace("|", "\\|").replace("\n", " ")
    return text if len(text) <= NOTE_CHARS else text[: NOTE_CHARS - 1] + "…"


def _pair(worst: str | None, mode: str | None) -> str:
    if worst is None:
        return "—"
    return worst if worst == mode else f"{worst} ({mode})"


def _ms(value: float | None) -> str:
    return "—" if value is None else f"{value:.1f}"


def _rss(before: int | None, after: int | None) -> str:
    if before is None or after is None:
        return "—"
    return f"{before:,} → {after:,} ({after - before:+,})"


def markdown_table(report: dict[str, Any]) -> str:
    """The rows as a Markdown table, with the command and machine below it."""
    head = (
        "| case | survived | as documented | /diagnostics | values `level` | fallback / cycles "
        "| latency p50 / max [ms] | RSS before → after [KiB] | note |"
    )
    lines = [head, "|" + "---|" * 9]
    for r in report["rows"]:
        documented = "yes" if r["as_expected"] else f"**no**: {r['deviation']}"
        lines.append(
            "| "
            + " | ".join(
                [
                    f"`{r['case']}`",
                    "yes" if r["survived"] else "**no**",
                    _cell(documented),
                    _pair(r["diag_worst"], r["diag_most_frequent"]),
                    _pair(r["values_worst"], r["values_most_frequent"]),
                    f"{r['fallback_cycles']} / {r['cycles']}",
                    f"{_ms(r['latency_p50_ms'])} / {_ms(r['latency_max_ms'])}",
                    _rss(r["rss_before_kib"], r["rss_after_kib"]),
                    _cell(r["note"]),
                ]
            )
            + " |"
        )
    m = report["machine"]
    lines += [
        "",
        f"Levels: worst (most frequent) during the fault, after its first {FAULT_SETTLE_S:g} s. "
        f"`{report['command']}`, {report['seconds']:g} s per fault, {report['duration_s']:g} s "
        f"in all; {m['cpus']} CPUs, {m['platform']}, Python {m['python']}, load "
        f"{m['load_average'][0]:g} → {m['load_average_end'][0]:g}. Logs: {report['logs']}",
    ]
    return "\n".join(lines)


def _parse(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="cormcts_faults", description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument(
        "--cases", default="", help=f"comma-separated cases (default all: {','.join(CASE_NAMES)})"
    )
    parser.add_argument(
        "--seconds", type=float, default=DEFAULT_SECONDS, help="fault duration per case [s]"
    )
    parser.add_argument(
        "--log-dir", type=Path, default=None, help="node logs (default: a temp dir)"
    )
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = _parse(argv)
    names = [n.strip() for n in args.cases.split(",") if n.strip()]
    try:
        select_cases(names)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    command = " ".join(["python -m cormcts_ros.faults", *(sys.argv[1:] if argv is None else argv)])
    report = run_campaign(names, args.seconds, args.log_dir, command)
    print(json.dumps(report, indent=2) if args.json else markdown_table(report))
    return 0 if all(r["survived"] for r in report["rows"]) else 1


if __name__ == "__main__":
    sys.exit(main())
