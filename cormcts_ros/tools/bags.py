"""Record the planner's inputs and outputs to a rosbag2 bag, and replay a bag into a planner.

``python -m cormcts_ros.tools.bags record --out DIR --duration S [--storage mcap|sqlite3]``
subscribes *raw* (serialized CDR, no decoding) to the planner's input topics
(``ego/odometry``, ``perception/objects``) and output topics (``planner/maneuver``,
``planner/maneuver_values``, ``planner/debug``) and writes every message with its receive
time into a rosbag2 bag (rosbags' writer; MCAP by default).

``python -m cormcts_ros.tools.bags replay --bag DIR`` reproduces the recorded decisions
with a running ``planner_node`` (started by the user with the same parameters and seed, and
``use_sim_time:=true``: the replay publishes ``/clock``, as ``ros2 bag play --clock`` does, so
that the recorded stamps are fresh on the planner's clock):
it reads the recorded decisions (``planner/maneuver_values``); each names the header
stamps of the odometry and object list it planned on (``input_stamps_ns``). For each
recorded decision in turn, the replay publishes exactly that input pair (the recorded
bytes, refreshed at :data:`REFRESH_HZ` so that it never goes stale) until the planner
publishes a decision made on it, then compares the planner's two choices (the planner's
own maneuver; the supervised one is reported beside it, see :class:`ReplayReport`) and
moves on. While one pair is replayed, ``/clock`` runs in real time from the pair's newest
stamp (it steps back to the next pair's stamp when a pair took longer than the recorded gap).
This *lockstep* replay makes the comparison independent of the timer phase: a replay
at recorded timing would let the new node's timer sample other odometry messages than
the recorded one did, so its decisions would differ for that reason alone. It prints
the agreement (matching decisions / compared decisions) and, with ``--json``, a JSON
object.

What can still differ: the supervised output (the supervisor's timers run on the replaying node's
clock, and its history before the bag begins is unknown); a decision that the recorded planner cut
at its deadline (``stop_reason: deadline``, recorded or replayed) depends on the machine's speed
and is counted as ``deadline_cut``, not compared; recorded cycles that
fell back because of stale or missing inputs are not compared (they depend on timing). Needs the
``bag`` extra (``pip install .[bag]``: rosbags).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cormcts_ros.planner.decision import DEADLINE_STOP
from cormcts_ros.ros.planning_cycle import INPUT_FALLBACK_STOP

MSGTYPES: dict[str, str] = {  # topic -> ROS message type, for the bag's connections
    "ego/odometry": "nav_msgs/msg/Odometry",
    "perception/objects": "visualization_msgs/msg/MarkerArray",
    "planner/maneuver": "std_msgs/msg/String",
    "planner/maneuver_values": "std_msgs/msg/String",
    "planner/debug": "std_msgs/msg/String",
}
INPUT_TOPICS = ("ego/odometry", "perception/objects")
VALUES_TOPIC = "planner/maneuver_values"
STORAGES = ("mcap", "sqlite3")
BAG_VERSION = 9  # rosbag2 metadata version written (Jazzy reads it)
# [Hz] the replayed input pair is republished this often (newer than any stale timeout)
REFRESH_HZ = 20.0
# [s] wait this long for the planner's decision on one input pair (paper rate: 1.1 s)
DECISION_TIMEOUT_S = 15.0
DISCOVERY_TIMEOUT_S = 20.0  # [s] wait this long for the planner's first decision
NS_PER_S = 1_000_000_000
CLOCK_QOS_DEPTH = 10  # /clock: reliable, keep last 10 (rclpy's time source reads best effort)


def _ros_classes() -> dict[str, Any]:
    from nav_msgs.msg import Odometry
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    return {
        "nav_msgs/msg/Odometry": Odometry,
        "visualization_msgs/msg/MarkerArray": MarkerArray,
        "std_msgs/msg/String": String,
    }


def _qos(topic: str) -> Any:
    from cormcts_ros.ros import topics

    return topics.SENSOR_QOS if topic in INPUT_TOPICS else topics.DECISION_QOS


# --- record -----------------------------------------------------------------------------------


def record(out: Path, duration_s: float, storage: str = "mcap") -> dict[str, int]:
    """Record the planner's topics for ``duration_s`` into the new bag ``out``; returns counts per
    topic."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    writer = Writer(out, version=BAG_VERSION, storage_plugin=plugin)
    writer.open()
    counts = {topic: 0 for topic in MSGTYPES}
    rclpy.init()
    node = rclpy.create_node("cormcts_bag_recorder")
    classes = _ros_classes()
    try:
        for topic, msgtype in MSGTYPES.items():
            connection = writer.add_connection(topic, msgtype, typestore=typestore)

            def on_raw(data: bytes, topic: str = topic, connection: Any = connection) -> None:
                writer.write(connection, node.get_clock().now().nanoseconds, data)
                counts[topic] += 1

            node.create_subscription(classes[msgtype], topic, on_raw, _qos(topic), raw=True)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        deadline = time.monotonic() + duration_s
        while time.monotonic() < deadline and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    finally:
        writer.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return counts


# --- reading a bag ----------------------------------------------------------------------------


@dataclass
class RecordedRun:
    """What a bag holds: raw inputs by header stamp, and the recorded decisions in order."""

    odometry: dict[int, bytes] = field(
        default_factory=dict
    )  # header stamp [ns] -> serialized Odometry
    objects: dict[int, bytes] = field(
        default_factory=dict
    )  # header stamp [ns] -> serialized MarkerArray
    decisions: list[dict[str, Any]] = field(
        default_factory=list
    )  # values payloads, in recording order


def _header_stamp_ns(header: Any) -> int:
    return int(header.stamp.sec) * NS_PER_S + int(header.stamp.nanosec)


def read_bag(path: Path) -> RecordedRun:
    """Read a bag written by :func:`record` (inputs keyed by header stamp)."""
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from rosbags.rosbag2 import Reader
    from std_msgs.msg import String
    from visualization_msgs.msg import MarkerArray

    run = RecordedRun()
    with Reader(path) as reader:
        for connection, _, raw in reader.messages():
            data = bytes(raw)
            if connection.topic == "ego/odometry":
                run.odometry[_header_stamp_ns(deserialize_message(data, Odometry).header)] = data
            elif connection.topic == "perception/objects":
                msg = deserialize_message(data, MarkerArray)
                if msg.markers:
                    run.objects[_header_stamp_ns(msg.markers[0].header)] = data
            elif connection.topic == VALUES_TOPIC:
                run.decisions.append(json.loads(deserialize_message(data, String).data))
    return run


def replayable(run: RecordedRun) -> list[dict[str, Any]]:
    """Recorded decisions that were planned (not an input fallback) on inputs the bag holds."""
    out = []
    for d in run.decisions:
        stamps = d.get("input_stamps_ns") or {}
        if (
            d.get("stop_reason") == INPUT_FALLBACK_STOP
            or stamps.get("ego") not in run.odometry
            or stamps.get("objects") not in run.objects
        ):
            continue
        out.append(d)
    return out


# --- replay -----------------------------------------------------------------------------------


def planner_choice(payload: dict[str, Any]) -> str:
    """The planner's own maneuver of a values payload (before the supervisor; ``chosen``
    when the payload predates the supervisor fields)."""
    return str(payload.get("planner_maneuver") or payload["chosen"])


@dataclass
class ReplayReport:
    """Recorded vs replayed decisions, pairwise: the planner's own choices (compared), and
    the supervised (published) ones, reported as ``supervised_agreement``.

    The planner's choice is a function of the inputs and the seed when its search ran to its
    node budget. A search cut at its deadline (recorded or replayed: ``stop_reason:
    deadline``) depends on the machine's speed, so that pair is counted as ``deadline_cut``
    and not compared. The supervised choice also depends on the supervisor's history (a
    lane change that ended just before the bag begins still blocks a new one for
    ``lane_change_hold_s``), which a replay cannot rebuild when the recording starts
    mid-maneuver.
    """

    recorded: list[str] = field(default_factory=list)
    replayed: list[str | None] = field(
        default_factory=list
    )  # None: no decision on that input in time
    recorded_supervised: list[str] = field(default_factory=list)
    replayed_supervised: list[str | None] = field(default_factory=list)
    recorded_stop_reasons: list[str] = field(default_factory=list)
    replayed_stop_reasons: list[str | None] = field(default_factory=list)
    input_fallbacks: int = 0  # replayed cycles that fell back on a pair and were planned again

    def _cut(self, index: int) -> bool:
        """Pair ``index`` had a search cut at its deadline (recorded or replayed)."""
        reasons = (
            self.recorded_stop_reasons[index : index + 1]
            + self.replayed_stop_reasons[index : index + 1]
        )
        return DEADLINE_STOP in reasons

    def _comparable(self) -> list[int]:
        return [i for i, r in enumerate(self.replayed) if r is not None and not self._cut(i)]

    @property
    def compared(self) -> int:
        return len(self._comparable())

    @property
    def deadline_cut(self) -> int:
        return sum(1 for i, r in enumerate(self.replayed) if r is not None and self._cut(i))

    @property
    def matches(self) -> int:
        return sum(1 for i in self._comparable() if self.recorded[i] == self.replayed[i])

    @property
    def agreement(self) -> float:
        return self.matches / self.compared if self.compared else 0.0

    def as_dict(self) -> dict[str, Any]:
        comparable = self._comparable()
        mismatches = [
            {
                "index": i,
                "recorded": self.recorded[i],
                "replayed": self.replayed[i],
                "recorded_stop_reason": _at(self.recorded_stop_reasons, i),
                "replayed_stop_reason": _at(self.replayed_stop_reasons, i),
            }
            for i in comparable
            if self.recorded[i] != self.replayed[i]
        ]
        supervised = sum(
            1 for i in comparable if self.recorded_supervised[i] == self.replayed_supervised[i]
        )
        return {
            "recorded": len(self.recorded),
            "compared": self.compared,
            "deadline_cut": self.deadline_cut,
            "input_fallbacks": self.input_fallbacks,
            "matches": self.matches,
            "agreement": round(self.agreement, 4),
            "mismatches": mismatches,
            "supervised_agreement": round(supervised / self.compared, 4) if self.compared else 0.0,
        }


def _at(values: list[Any], index: int) -> Any:
    return values[index] if index < len(values) else None


def replay(path: Path, decision_timeout_s: float = DECISION_TIMEOUT_S) -> ReplayReport:
    """Replay the bag's inputs decision by decision into a running planner_node and compare."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    run = read_bag(path)
    wanted = replayable(run)
    report = ReplayReport(
        recorded=[planner_choice(d) for d in wanted],
        recorded_supervised=[str(d["chosen"]) for d in wanted],
        recorded_stop_reasons=[str(d.get("stop_reason")) for d in wanted],
    )
    classes = _ros_classes()
    rclpy.init()
    node = rclpy.create_node("cormcts_bag_replay")
    seen: list[dict[str, Any]] = []
    try:
        ego_pub = node.create_publisher(
            classes[MSGTYPES["ego/odometry"]], "ego/odometry", _qos("ego/odometry")
        )
        objects_pub = node.create_publisher(
            classes[MSGTYPES["perception/objects"]],
            "perception/objects",
            _qos("perception/objects"),
        )
        node.create_subscription(
            String, VALUES_TOPIC, lambda m: seen.append(json.loads(m.data)), _qos(VALUES_TOPIC)
        )
        clock_pub = node.create_publisher(Clock, "/clock", CLOCK_QOS_DEPTH)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        for index, decision in enumerate(wanted):
            stamps = decision["input_stamps_ns"]
            pair = (run.odometry[stamps["ego"]], run.objects[stamps["objects"]])
            timeout_s = decision_timeout_s + (DISCOVERY_TIMEOUT_S if index == 0 else 0.0)
            publishers = (ego_pub, objects_pub, clock_pub)
            payload, fallbacks = _decide_on(executor, publishers, pair, stamps, seen, timeout_s)
            report.input_fallbacks += fallbacks
            report.replayed.append(None if payload is None else planner_choice(payload))
            report.replayed_supervised.append(None if payload is None else str(payload["chosen"]))
            report.replayed_stop_reasons.append(
                None if payload is None else str(payload.get("stop_reason"))
            )
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return report


def _decide_on(
    executor: Any,
    publishers: tuple[Any, Any, Any],
    pair: tuple[bytes, bytes],
    stamps: dict[str, int],
    seen: list[dict[str, Any]],
    timeout_s: float,
) -> tuple[dict[str, Any] | None, int]:
    """Publish one recorded input pair (and /clock from its stamps on) until the planner plans
    on it: its values payload (None: timeout) and how many input fallbacks came first.

    A fallback on the pair (its inputs stale on the planner's clock: a timer tick late on a
    loaded machine, or the clock's first jump) depends on timing, not on the inputs, so the
    clock restarts at the pair's stamp and the replay waits for the next cycle.
    """
    from rosgraph_msgs.msg import Clock

    ego_pub, objects_pub, clock_pub = publishers
    start = len(seen)
    started_ns = time.monotonic_ns()
    deadline_ns = started_ns + int(timeout_s * NS_PER_S)
    base_ns = max(stamps.values())
    next_publish = 0
    fallbacks = 0
    while time.monotonic_ns() < deadline_ns:
        for payload in seen[start:]:
            if payload.get("input_stamps_ns") != stamps:
                continue
            if payload.get("stop_reason") != INPUT_FALLBACK_STOP:
                return payload, fallbacks
            fallbacks += 1
            started_ns = time.monotonic_ns()
        start = len(seen)
        now_ns = time.monotonic_ns()
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(base_ns + now_ns - started_ns, NS_PER_S)
        clock_pub.publish(clock)
        if now_ns >= next_publish:
            ego_pub.publish(pair[0])
            objects_pub.publish(pair[1])
            next_publish = now_ns + int(NS_PER_S / REFRESH_HZ)
        executor.spin_once(timeout_sec=0.01)
    return None, fallbacks


# --- CLI --------------------------------------------------------------------------------------


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="cormcts_bag", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="record the planner's inputs and outputs into a new bag")
    rec.add_argument(
        "--out", type=Path, required=True, help="bag directory to create (must not exist)"
    )
    rec.add_argument("--duration", type=float, required=True, help="[s] how long to record")
    rec.add_argument("--storage", choices=STORAGES, default="mcap")
    rep = sub.add_parser(
        "replay", help="replay a bag's inputs into a running planner_node and compare"
    )
    rep.add_argument("--bag", type=Path, required=True)
    rep.add_argument(
        "--timeout",
        type=float,
        default=DECISION_TIMEOUT_S,
        help="[s] wait this long for the planner's decision on each input pair",
    )
    rep.add_argument("--json", action="store_true", help="print one JSON object")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Console entry point (``cormcts_bag``). ROS arguments are not taken: use the environment."""
    args = _parser().parse_args(argv)
    if args.command == "record":
        if args.out.exists():
            print(f"error: {args.out} exists; the bag directory must be new", file=sys.stderr)
            return 2
        counts = record(args.out, args.duration, args.storage)
        print(json.dumps({"bag": str(args.out), "storage": args.storage, "messages": counts}))
        return 0
    if not args.bag.exists():
        print(f"error: no bag at {args.bag}", file=sys.stderr)
        return 2
    report = replay(args.bag, args.timeout)
    if args.json:
        print(json.dumps(report.as_dict()))
    else:
        print(
            f"replayed {report.compared} of {len(report.recorded)} recorded decisions: "
            f"{report.matches} agree, agreement {100.0 * report.agreement:.1f} %"
            f" ({report.deadline_cut} cut at a deadline, not compared)"
        )
        for m in report.as_dict()["mismatches"]:
            print(f"  decision {m['index']}: recorded {m['recorded']}, replayed {m['replayed']}")
    return 0 if report.compared else 1


if __name__ == "__main__":
    sys.exit(main())
