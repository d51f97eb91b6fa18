"""Traffic of the generated families: empty to congested, queues, stalled vehicles, trucks.

A scenario file may give a ``traffic`` section; :func:`generate_traffic` turns it, with the
instance's seeded generator, into vehicle entries (the mappings of a file's ``vehicles``
list, validated by :func:`cormcts_ros.worlds.scenario.build_instance` like written ones).
Every field can be drawn by the file's ``family`` section (``traffic.density_veh_per_km:
[0, 60]``, ``traffic.queue.mean_gap_m: [3, 60]``...). What it places, in this order:

1. ``slow_vehicle``: one vehicle ``ahead_m`` ahead of the ego in ``lane`` (``ego``: the
   ego's lane), stalled (role ``stalled``: stands for the whole episode) with probability
   ``stalled_share``, else very slow at ``speed_kph`` (role ``lead``: keeps its speed and
   lane, the paper's slow vehicle).
2. ``queue``: a queue in ``lane`` (``continuing``: the lane an ending lane merges into)
   from ``start_m`` behind the ego to ``past_lane_drop_m`` past the lane drop (or to
   ``end_m`` ahead of the ego without one). Bumper gaps are ``STANDSTILL_GAP_M`` plus a
   gamma variate (shape ``QUEUE_GAP_SHAPE``) with mean ``mean_gap_m``: 3 m is a dense,
   crawling queue, 60 m free traffic. The queue drives at the speed its mean gap allows
   (``(gap - s0) / T``, at least ``QUEUE_MIN_SPEED_MPS``, at most the fastest
   ``speed_fraction`` of the limit) and keeps its lane (role ``queue``). Between the ego
   and the lane end it leaves at least one gap of ``MERGE_GAP_M`` (the ego's length plus
   two standstill gaps), so a merge is always possible.
3. background in every other lane (with a queue and a lane drop, not in the ending lane
   either: its traffic has merged into the queue): a renewal process with
   ``density_veh_per_km`` per lane (0: empty; 60: congested, 17 m spacing) over
   ``span_m`` around the ego; desired speeds
   ``speed_fraction`` of the limit, trucks at most ``truck_max_speed_kph``.

Start speeds (the ego's too, :func:`capped_start_speed_mps`) are capped so that every
vehicle can stop behind its leader braking at ``PLACEMENT_DECEL_MPS2``: dense traffic
starts slow and speeds up toward its desired speeds as the gaps allow.

Each queue or background vehicle is a truck (``truck_length_m``, 2.5 m wide) with
probability ``truck_share``. Nobody is placed within ``LANE_END_CLEARANCE_M`` of the end of
its lane or ``JUNCTION_CLEARANCE_M`` of a junction (SUMO places nobody on one), within
``EGO_CLEARANCE_M`` of the ego in the ego's lane, or in the ego's lane
between the ego and the slow vehicle (plus ``CORRIDOR_MARGIN_M``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np

from cormcts_ros.planner.config import ConfigError
from cormcts_ros.planner.road import Road
from cormcts_ros.worlds.road_layout import RoadLayout, check_known_keys, resolve_lane

KPH_PER_MPS = 3.6  # [km/h per m/s]
ROLE_TRAFFIC = "traffic"  # drives and changes lanes (the world's traffic model)
ROLE_LEAD = "lead"  # the paper's slow vehicle: keeps its speed and lane
ROLE_QUEUE = "queue"  # a queued vehicle: keeps its speed and lane
ROLE_STALLED = "stalled"  # stands for the whole episode
VEHICLE_ROLES: tuple[str, ...] = (ROLE_TRAFFIC, ROLE_LEAD, ROLE_QUEUE, ROLE_STALLED)
KEEPS_LANE_ROLES: frozenset[str] = frozenset({ROLE_LEAD, ROLE_QUEUE, ROLE_STALLED})

CAR_LENGTH_M = 4.5  # [m] = the scenario files' default vehicle
CAR_WIDTH_M = 1.8  # [m]
TRUCK_WIDTH_M = 2.5  # [m]
MIN_TRUCK_LENGTH_M = 12.0  # [m] a rigid truck
MAX_TRUCK_LENGTH_M = 18.75  # [m] an articulated truck (EU limit 18.75 m)
STANDSTILL_GAP_M = 2.5  # [m] smallest bumper gap placed (SUMO's minGap; the own IDM's s0 is 2 m)
TIME_HEADWAY_S = 1.2  # [s] a vehicle behind a gap g is placed at most (g - s0) / T fast (IDM T)
EGO_LENGTH_M = 4.5  # [m] = PlannerConfig().vehicle.length_m
MERGE_GAP_M = EGO_LENGTH_M + 2.0 * STANDSTILL_GAP_M  # [m] a queue leaves at least one such gap
QUEUE_GAP_SHAPE = 3.0  # [-] gamma shape of queue gaps (coefficient of variation 0.58)
QUEUE_MIN_SPEED_MPS = 2.0  # [m/s] a queue crawls (a standing one would stand for ever)
PLACEMENT_DECEL_MPS2 = 3.0  # [m/s^2] every placed vehicle (the ego too) can stop behind its
PLACEMENT_REACTION_S = 1.0  # [s] leader braking this hard, after this reaction time
MAX_DENSITY_VEH_PER_KM = 120.0  # [veh/km/lane] jam density (8 m per car)
LANE_END_CLEARANCE_M = 30.0  # [m] vehicles are placed this far before their lane's end
JUNCTION_CLEARANCE_M = 20.0  # [m] and this far from a junction (lane drop, split), any lane
EGO_CLEARANCE_M = 15.0  # [m] centre distance to the ego in the ego's lane
CORRIDOR_MARGIN_M = 25.0  # [m] the ego's lane stays free up to the slow vehicle + this


def _pair(value: Any, where: str) -> tuple[float, float]:
    if not (isinstance(value, (list, tuple)) and len(value) == 2):
        raise ConfigError(f"{where}: must be a [low, high] pair, got {value!r}")
    low, high = float(value[0]), float(value[1])
    if not (math.isfinite(low) and math.isfinite(high) and low <= high):
        raise ConfigError(f"{where}: must be finite with low <= high, got {value!r}")
    return low, high


@dataclass(frozen=True)
class QueueSpec:
    """A queue in one lane with a drawn gap distribution."""

    lane: Any = "continuing"  # index or lane name (road_layout.LANE_NAMES)
    mean_gap_m: float = 10.0  # [m] mean bumper gap (>= STANDSTILL_GAP_M)
    start_m: float = -60.0  # [m] relative to the ego: the queue's tail
    end_m: float = 300.0  # [m] relative to the ego: its head (without a lane drop)
    past_lane_drop_m: float | None = 50.0  # [m] with a lane drop: its head this far past it

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mean_gap_m) and self.mean_gap_m >= STANDSTILL_GAP_M):
            raise ConfigError(
                f"traffic.queue.mean_gap_m: must be >= {STANDSTILL_GAP_M} m, got "
                f"{self.mean_gap_m!r}"
            )
        if not self.start_m < self.end_m:
            raise ConfigError("traffic.queue: start_m must be below end_m")


@dataclass(frozen=True)
class SlowVehicleSpec:
    """One stalled or very slow vehicle ahead of the ego."""

    lane: Any = "ego"  # "ego": the ego's lane; else an index or lane name
    ahead_m: float = 100.0  # [m] centre distance ahead of the ego
    speed_kph: float = 10.0  # [km/h] when it is not stalled
    stalled_share: float = 0.0  # [-] probability that it stands

    def __post_init__(self) -> None:
        if not (math.isfinite(self.ahead_m) and self.ahead_m > EGO_CLEARANCE_M):
            raise ConfigError(
                f"traffic.slow_vehicle.ahead_m: must be > {EGO_CLEARANCE_M} m, "
                f"got {self.ahead_m!r}"
            )
        if not (math.isfinite(self.speed_kph) and self.speed_kph >= 0.0):
            raise ConfigError(
                f"traffic.slow_vehicle.speed_kph: must be >= 0, got {self.speed_kph!r}"
            )
        if not 0.0 <= self.stalled_share <= 1.0:
            raise ConfigError("traffic.slow_vehicle.stalled_share: must be in [0, 1]")


@dataclass(frozen=True)
class TrafficMix:
    """The ``traffic`` section of a scenario file (see the module docstring)."""

    density_veh_per_km: float = 0.0  # [veh/km] per lane, background; 0 = empty
    span_m: tuple[float, float] = (-80.0, 400.0)  # [m] background around the ego
    speed_fraction: tuple[float, float] = (0.7, 1.0)  # [-] of the limit, desired speeds
    truck_share: float = 0.0  # [-] of queue and background vehicles
    truck_length_m: tuple[float, float] = (MIN_TRUCK_LENGTH_M, 18.0)  # [m]
    truck_max_speed_kph: float = 90.0  # [km/h]
    queue: QueueSpec | None = None
    slow_vehicle: SlowVehicleSpec | None = None

    def __post_init__(self) -> None:
        if not (
            math.isfinite(self.density_veh_per_km)
            and 0.0 <= self.density_veh_per_km <= MAX_DENSITY_VEH_PER_KM
        ):
            raise ConfigError(
                f"traffic.density_veh_per_km: must be in [0, {MAX_DENSITY_VEH_PER_KM:g}], got "
                f"{self.density_veh_per_km!r}"
            )
        if not 0.0 <= self.truck_share <= 1.0:
            raise ConfigError(f"traffic.truck_share: must be in [0, 1], got {self.truck_share!r}")
        low, high = self.truck_length_m
        if not MIN_TRUCK_LENGTH_M <= low <= high <= MAX_TRUCK_LENGTH_M:
            raise ConfigError(
                f"traffic.truck_length_m: must lie in [{MIN_TRUCK_LENGTH_M}, "
                f"{MAX_TRUCK_LENGTH_M}] m, got {self.truck_length_m!r}"
            )
        if not 0.0 < self.speed_fraction[0] <= self.speed_fraction[1] <= 1.2:
            raise ConfigError("traffic.speed_fraction: must be 0 < low <= high <= 1.2")
        if not self.truck_max_speed_kph > 0.0:
            raise ConfigError("traffic.truck_max_speed_kph: must be > 0")

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "TrafficMix":
        known = {
            "density_veh_per_km",
            "span_m",
            "speed_fraction",
            "truck_share",
            "truck_length_m",
            "truck_max_speed_kph",
            "queue",
            "slow_vehicle",
        }
        check_known_keys(data, known, "traffic")
        queue = data.get("queue")
        if queue is not None:
            check_known_keys(queue, set(QueueSpec.__dataclass_fields__), "traffic.queue")
            drop = queue.get("past_lane_drop_m", 50.0)
            queue = QueueSpec(
                queue.get("lane", "continuing"),
                float(queue.get("mean_gap_m", 10.0)),
                float(queue.get("start_m", -60.0)),
                float(queue.get("end_m", 300.0)),
                None if drop is None else float(drop),
            )
        slow = data.get("slow_vehicle")
        if slow is not None:
            check_known_keys(
                slow, set(SlowVehicleSpec.__dataclass_fields__), "traffic.slow_vehicle"
            )
            slow = SlowVehicleSpec(
                slow.get("lane", "ego"),
                float(slow.get("ahead_m", 100.0)),
                float(slow.get("speed_kph", 10.0)),
                float(slow.get("stalled_share", 0.0)),
            )
        return cls(
            float(data.get("density_veh_per_km", 0.0)),
            _pair(data.get("span_m", [-80.0, 400.0]), "traffic.span_m"),
            _pair(data.get("speed_fraction", [0.7, 1.0]), "traffic.speed_fraction"),
            float(data.get("truck_share", 0.0)),
            _pair(
                data.get("truck_length_m", [MIN_TRUCK_LENGTH_M, 18.0]), "traffic.truck_length_m"
            ),
            float(data.get("truck_max_speed_kph", 90.0)),
            queue,
            slow,
        )


def gap_speed_mps(gap_m: float) -> float:
    """The speed at which ``gap_m`` is the equilibrium gap, (gap - s0) / T (IDM): a queue's
    speed from its mean gap."""
    return max(gap_m - STANDSTILL_GAP_M, 0.0) / TIME_HEADWAY_S


def safe_speed_mps(gap_m: float, leader_speed_mps: float) -> float:
    """Highest speed that still stops behind a leader braking at PLACEMENT_DECEL_MPS2.

    v tau + v^2 / 2b <= g + vl^2 / 2b with g = gap - STANDSTILL_GAP_M: the start of an
    episode is never a collision that nobody can avoid.
    """
    b, tau = PLACEMENT_DECEL_MPS2, PLACEMENT_REACTION_S
    g = max(gap_m - STANDSTILL_GAP_M, 0.0)
    return max(-b * tau + math.sqrt((b * tau) ** 2 + leader_speed_mps**2 + 2.0 * b * g), 0.0)


def capped_start_speed_mps(
    s_m: float,
    lane: int,
    length_m: float,
    speed_mps: float,
    others: Iterable[Any],
    lane_end_s_m: float = math.inf,
) -> float:
    """``speed_mps`` capped by :func:`safe_speed_mps` behind the nearest of ``others``
    (objects with ``s_m``, ``lane``, ``speed_mps``, ``length_m``) ahead in ``lane`` and
    before the lane's end (a standing obstacle)."""
    front = s_m + 0.5 * length_m
    speed = min(speed_mps, safe_speed_mps(lane_end_s_m - front + STANDSTILL_GAP_M, 0.0))
    ahead = [o for o in others if o.lane == lane and o.s_m > s_m]
    if not ahead:
        return speed
    leader = min(ahead, key=lambda o: o.s_m)
    gap = leader.s_m - s_m - 0.5 * (leader.length_m + length_m)
    return min(speed, safe_speed_mps(gap, leader.speed_mps))


@dataclass
class _Placed:
    s_m: float
    lane: int
    speed_mps: float  # [m/s] at the start
    length_m: float
    width_m: float
    role: str
    desired_mps: float  # [m/s] what it drives toward


class _Generator:
    """One instance's traffic (state: what is placed so far)."""

    def __init__(
        self,
        mix: TrafficMix,
        road: Road,
        layout: RoadLayout | None,
        ego_s_m: float,
        ego_lane: int,
        rng: np.random.Generator,
    ) -> None:
        self.mix, self.road, self.layout, self.rng = mix, road, layout, rng
        self.ego_s_m, self.ego_lane = ego_s_m, ego_lane
        self.placed: list[_Placed] = []
        self.corridor_end_m = -math.inf  # ego's lane kept free up to here (a slow vehicle)

    # --- what a vehicle is --------------------------------------------------------------

    def _body(self) -> tuple[float, float, bool]:
        """(length, width, is truck), drawn."""
        if self.mix.truck_share > 0.0 and self.rng.random() < self.mix.truck_share:
            return float(self.rng.uniform(*self.mix.truck_length_m)), TRUCK_WIDTH_M, True
        return CAR_LENGTH_M, CAR_WIDTH_M, False

    def _desired_mps(self, lane: int, truck: bool) -> float:
        speed = float(self.rng.uniform(*self.mix.speed_fraction)) * self.road.speed_limit_mps(lane)
        return min(speed, self.mix.truck_max_speed_kph / KPH_PER_MPS) if truck else speed

    def _fits(self, lane: int, s_m: float, length_m: float) -> bool:
        """In a lane that exists there (clear of its end), clear of the ego and its corridor."""
        rear, front = s_m - 0.5 * length_m, s_m + 0.5 * length_m
        if not (
            self.road.lane_exists(lane, rear)
            and self.road.lane_exists(lane, front + LANE_END_CLEARANCE_M)
        ):
            return False
        junctions = self.layout.junction_stations_m if self.layout is not None else ()
        if any(abs(s_m - x) < JUNCTION_CLEARANCE_M + 0.5 * length_m for x in junctions):
            return False
        if lane == self.ego_lane:
            if abs(s_m - self.ego_s_m) < EGO_CLEARANCE_M + 0.5 * length_m:
                return False
            if self.ego_s_m < s_m <= self.corridor_end_m:
                return False
        return True

    def _clear_of_placed(self, lane: int, s_m: float, length_m: float) -> bool:
        return all(
            p.lane != lane or abs(p.s_m - s_m) >= 0.5 * (p.length_m + length_m) + STANDSTILL_GAP_M
            for p in self.placed
        )

    # --- the three parts ---------------------------------------------------------------

    def slow_vehicle(self) -> None:
        spec = self.mix.slow_vehicle
        if spec is None:
            return
        lane = (
            self.ego_lane
            if spec.lane == "ego"
            else resolve_lane(spec.lane, self.layout, self.road.lane_count, self.rng)
        )
        stalled = bool(self.rng.random() < spec.stalled_share)
        length, width, _ = self._body()
        s = self.ego_s_m + spec.ahead_m
        if not self.road.lane_exists(lane, s + 0.5 * length):
            raise ConfigError(f"traffic.slow_vehicle: lane {lane} does not exist at s={s:.0f} m")
        speed = 0.0 if stalled else spec.speed_kph / KPH_PER_MPS
        role = ROLE_STALLED if stalled else ROLE_LEAD
        self.placed.append(_Placed(s, lane, speed, length, width, role, speed))
        if lane == self.ego_lane:
            self.corridor_end_m = s + CORRIDOR_MARGIN_M

    def queue(self) -> int | None:
        """Place the queue; its lane (None without one)."""
        spec = self.mix.queue
        if spec is None:
            return None
        lane = resolve_lane(spec.lane, self.layout, self.road.lane_count, self.rng)
        drop = self.layout.lane_drop_s_m if self.layout is not None else None
        head = (
            drop + spec.past_lane_drop_m
            if drop is not None and spec.past_lane_drop_m is not None
            else self.ego_s_m + spec.end_m
        )
        tail = self.ego_s_m + spec.start_m
        fastest = self.mix.speed_fraction[1] * self.road.speed_limit_mps(lane)
        speed = min(max(gap_speed_mps(spec.mean_gap_m), QUEUE_MIN_SPEED_MPS), fastest)
        bodies: list[tuple[float, float, bool]] = []
        gaps: list[float] = []  # gaps[k]: bumper gap behind vehicle k
        extra_mean = spec.mean_gap_m - STANDSTILL_GAP_M
        span = 0.0
        while span < head - tail:
            bodies.append(self._body())
            extra = (
                float(self.rng.gamma(QUEUE_GAP_SHAPE, extra_mean / QUEUE_GAP_SHAPE))
                if extra_mean > 0.0
                else 0.0
            )
            gaps.append(STANDSTILL_GAP_M + extra)
            span += bodies[-1][0] + gaps[-1]
        centres = _queue_centres(head, bodies, gaps)
        merge_end = drop - LANE_END_CLEARANCE_M if drop is not None else head
        window = [
            k
            for k in range(len(gaps) - 1)
            if self.ego_s_m <= centres[k] - 0.5 * bodies[k][0] - gaps[k]
            and centres[k] <= merge_end
        ]
        if window and max(gaps[k] for k in window) < MERGE_GAP_M:
            gaps[window[int(self.rng.integers(0, len(window)))]] = MERGE_GAP_M
            centres = _queue_centres(head, bodies, gaps)
        for (length, width, _), s in zip(bodies, centres):
            if s - 0.5 * length < tail:
                break
            if self._fits(lane, s, length) and self._clear_of_placed(lane, s, length):
                self.placed.append(_Placed(s, lane, speed, length, width, ROLE_QUEUE, speed))
        return lane

    def background(self, queue_lane: int | None) -> None:
        density = self.mix.density_veh_per_km
        if density <= 0.0:
            return
        skipped = {queue_lane}
        if queue_lane is not None and self.layout is not None:
            skipped.add(self.layout.ending_lane)  # its traffic is in the queue already
        low, high = (self.ego_s_m + x for x in self.mix.span_m)
        mean_extra_m = max(1000.0 / density - CAR_LENGTH_M - STANDSTILL_GAP_M, 0.1)
        for lane in range(self.road.lane_count):
            if lane in skipped:
                continue
            front = low + float(self.rng.uniform(0.0, 1000.0 / density))
            while front < high:
                length, width, truck = self._body()
                s = front + 0.5 * length
                desired = self._desired_mps(lane, truck)
                if self._fits(lane, s, length) and self._clear_of_placed(lane, s, length):
                    self.placed.append(
                        _Placed(s, lane, desired, length, width, ROLE_TRAFFIC, desired)
                    )
                front = (
                    s + 0.5 * length + STANDSTILL_GAP_M + float(self.rng.exponential(mean_extra_m))
                )

    def capped(self) -> list[_Placed]:
        """By station; start speeds capped by :func:`safe_speed_mps` (leaders first), so
        dense traffic starts slow and speeds up toward its desired speeds as gaps allow."""
        ordered = sorted(self.placed, key=lambda p: -p.s_m)
        for k, p in enumerate(ordered):
            p.speed_mps = capped_start_speed_mps(
                p.s_m, p.lane, p.length_m, p.speed_mps, ordered[:k], self.road.lane_end_s_m(p.lane)
            )
        return ordered[::-1]


def _queue_centres(
    head_m: float, bodies: list[tuple[float, float, bool]], gaps: list[float]
) -> list[float]:
    """Centre stations from the head backwards: vehicle k, then gaps[k], then vehicle k + 1."""
    centres, front = [], head_m
    for (length, _, _), gap in zip(bodies, gaps):
        centres.append(front - 0.5 * length)
        front -= length + gap
    return centres


def generate_traffic(
    mix: TrafficMix,
    road: Road,
    layout: RoadLayout | None,
    ego_s_m: float,
    ego_lane: int,
    rng: np.random.Generator,
    first_id: int,
) -> list[dict[str, Any]]:
    """The vehicles of ``mix`` as scenario-file entries (ids from ``first_id``, by station)."""
    generator = _Generator(mix, road, layout, ego_s_m, ego_lane, rng)
    generator.slow_vehicle()
    queue_lane = generator.queue()
    generator.background(queue_lane)
    return [
        {
            "id": first_id + k,
            "s_m": round(p.s_m, 3),
            "lane": p.lane,
            "speed_kph": p.speed_mps * KPH_PER_MPS,
            "length_m": round(p.length_m, 3),
            "width_m": p.width_m,
            "role": p.role,
            "desired_speed_kph": p.desired_mps * KPH_PER_MPS,
        }
        for k, p in enumerate(generator.capped())
    ]
