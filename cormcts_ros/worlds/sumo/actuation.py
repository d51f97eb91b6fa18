"""Maps the planner's maneuvers onto SUMO commands for the ego.

Control modes while a policy drives the ego (documented in docs/sumo.md):

- Lane changes: ``setLaneChangeMode(ego, 256)``. Bits 0-7 are zero, so SUMO makes no
  lane change of its own (no strategic, cooperative, speed-gain or keep-right change);
  bits 8-9 = 1: a TraCI request (``changeLane``) is refused only when it would collide at
  once. Whether a gap is safe is the planner's judgement, as braking is (speed mode
  below): with mode 512 SUMO's own secure-gap rule vetoed the planner's merges, so the
  planner's lane-change safety was never tested and, in a dense queue at a lane drop,
  merges the planner judged acceptable were refused until the ego stood still (SUMO
  lane_end, vehicle profile: 95.0 % with 512, docs/sumo.md). SUMO's followers still
  react to a cut-in with their own model; if one cannot, the collision is counted
  against the ego. A request is held for one decision period
  and renewed while the planner keeps asking, so it lapses by itself when the planner
  changes its mind. SUMO runs lane changes continuously (``--lanechange.duration``, the
  core's 3 s); a started change is completed, new lane-change requests are ignored until
  the ego is back on a lane centre.
- Speed: ``setSpeedMode(ego, 6)``: bit 1 (maximum acceleration) and bit 2 (maximum
  deceleration of the vehicle type) are kept; bit 0 (safe speed) is OFF, so SUMO does not
  brake for the planner and a planner that drives into its leader *does* crash. Mode 31
  (all checks) would silently prevent every rear-end collision and hide planner errors.
  Right of way (bit 3) is off too: the networks have no conflicting streams.
  Each simulation step the commanded speed follows the maneuver's kinematics of the
  core (:class:`~cormcts_ros.planner.ManeuverConfig`): accelerate at ``accel_mps2`` to
  the lane's limit, hold, decelerate at ``decel_mps2``, stop at ``stop_decel_mps2``;
  during a lane change ``lane_change_accel_mps2`` up to the target lane's limit.
  ``setSpeed`` is sent every step.
- Lanes: the planner's lanes are the road's bands (:mod:`.route_road`); a request for
  band ``b`` asks SUMO for lane ``b - offset`` of the ego's edge, where ``offset`` is the
  band of that edge's lane 0 (0 on the generated networks). A band to the right of the
  edge's lanes is not requested; one to their left is, and SUMO ignores a lane that the
  edge does not have (as on the generated lane drops).
- When the tactical decision is over (the ego enters the junction of the exit or the
  intersection), :meth:`ManeuverActuator.release` hands the ego back to SUMO's own model
  (speed mode 31, ``setSpeed(-1)``) for the rest of the junction.
"""

from __future__ import annotations

from typing import Any

from cormcts_ros.planner.config import ManeuverConfig
from cormcts_ros.planner.maneuvers import Maneuver
from cormcts_ros.planner.road import Road
from cormcts_ros.planner.scene import EgoState

LANE_CHANGE_MODE_PLANNER = 256  # no own lane changes; TraCI requests unless they collide at once
SPEED_MODE_PLANNER = 6  # max accel + max decel respected; no safe speed: safety is the planner's
SPEED_MODE_SUMO = 31  # SUMO default: all speed checks
LANE_CHANGE_MODE_SUMO = 1621  # SUMO default: strategic, cooperative, speed gain, keep right
LANE_CHANGE_RUNNING_M = 0.2  # [m] farther than this from a lane centre = a lane change is running


class ManeuverActuator:
    """Turns one decision per period into SUMO lane-change requests and per-step speeds."""

    def __init__(
        self,
        sim: Any,
        ego_id: str,
        road: Road,
        maneuver_config: ManeuverConfig,
        request_hold_s: float,
    ) -> None:
        self.sim = sim
        self.ego_id = ego_id
        self.road = road
        self.config = maneuver_config
        self.request_hold_s = request_hold_s
        self.maneuver = Maneuver.KEEP_LANE_SAME_SPEED
        self.hold_speed_mps = 0.0
        self.target_lane: int | None = None
        self.lane_change_requests = 0
        self.engaged = False
        self.edge_band_offset = 0  # band of lane 0 of the ego's edge (bands != SUMO indices)

    def set_edge_bands(self, band_offset: int) -> None:
        """The ego's edge: its lane 0 is band ``band_offset``."""
        self.edge_band_offset = band_offset

    def engage(self, speed_mps: float = 0.0) -> None:
        """Take the ego away from SUMO's own model (modes above); hold ``speed_mps`` until
        commanded."""
        self.maneuver = Maneuver.KEEP_LANE_SAME_SPEED
        self.hold_speed_mps = speed_mps
        self.sim.vehicle.setLaneChangeMode(self.ego_id, LANE_CHANGE_MODE_PLANNER)
        self.sim.vehicle.setSpeedMode(self.ego_id, SPEED_MODE_PLANNER)
        self.engaged = True

    def release(self) -> None:
        """Give the ego back to SUMO's own car-following and lane-change model."""
        if not self.engaged:
            return
        self.sim.vehicle.setSpeedMode(self.ego_id, SPEED_MODE_SUMO)
        self.sim.vehicle.setSpeed(self.ego_id, -1.0)
        self.sim.vehicle.setLaneChangeMode(self.ego_id, LANE_CHANGE_MODE_SUMO)
        self.engaged = False

    def lane_change_running(self, ego: EgoState) -> bool:
        """True while the ego is between lane centres."""
        lane = self.road.lane_at_d(ego.d_m)
        return abs(ego.d_m - self.road.lane_center_d_m(lane)) > LANE_CHANGE_RUNNING_M

    def command(self, maneuver: Maneuver, ego: EgoState) -> bool:
        """Apply a new decision (called once per decision period); True when it requested a lane
        change."""
        self.maneuver = maneuver
        self.hold_speed_mps = ego.speed_mps
        lane = self.road.lane_at_d(ego.d_m)
        self.target_lane = lane
        if not maneuver.is_lane_change:
            return False
        target = lane + maneuver.lane_offset
        if not 0 <= target < self.road.lane_count:
            return False  # no lane there: the ego keeps its lane (the speed command still applies)
        self.target_lane = target
        sumo_lane = target - self.edge_band_offset
        if sumo_lane < 0:
            return False  # the band is not on this edge (it starts further on, to the right)
        if self.lane_change_running(ego):
            return False
        self.sim.vehicle.changeLane(self.ego_id, sumo_lane, self.request_hold_s)
        self.lane_change_requests += 1
        return True

    def speed_command_mps(self, speed_mps: float, dt_s: float) -> float:
        """The speed to command for the next step under the current maneuver."""
        m = self.config
        lane = self.target_lane if self.target_lane is not None else 0
        limit = self.road.speed_limit_mps(lane)
        maneuver = self.maneuver
        if maneuver is Maneuver.KEEP_LANE_SAME_SPEED:
            return self.hold_speed_mps
        if maneuver is Maneuver.KEEP_LANE_DECELERATE:
            return max(speed_mps - m.decel_mps2 * dt_s, 0.0)
        if maneuver is Maneuver.STOP:
            return max(speed_mps - m.stop_decel_mps2 * dt_s, 0.0)
        accel = (
            m.accel_mps2 if maneuver is Maneuver.KEEP_LANE_ACCELERATE else m.lane_change_accel_mps2
        )
        if speed_mps >= limit:
            return speed_mps  # at or above the limit: hold (as the core's bounded motion does)
        return min(speed_mps + accel * dt_s, limit)

    def step(self, speed_mps: float, dt_s: float) -> float:
        """Send this step's speed command; returns it."""
        speed = self.speed_command_mps(speed_mps, dt_s)
        self.sim.vehicle.setSpeed(self.ego_id, speed)
        return speed
