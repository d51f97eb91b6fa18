"""The CommonRoad world: a CommonRoad episode behind the common World protocol.

It is the own world (:class:`cormcts_ros.worlds.sim.world.World`: the ego's jerk-limited
controller with its AEB, the mission / off-road / goal / stuck / timeout rules, the
planner's scene) on the road built from the lanelet network, with two differences:

- the other vehicles are the recorded ones (:class:`.traffic.RecordedTraffic`, replayed
  or reactive), seen by the planner with their heading and lateral speed;
- collisions are between **oriented boxes in the world frame** (:mod:`.boxes`): the
  ego's box at its world pose (the road's yaw plus its heading relative to the road),
  each vehicle's at its recorded or reactive pose.

The world's time step is the scenario's ``dt``. Every step the world also logs the
ego's and the vehicles' world poses, from which :mod:`.scoring` writes the solution and
asks the drivability checker.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from cormcts_ros.worlds.commonroad.boxes import boxes_overlap
from cormcts_ros.worlds.commonroad.episode_setup import CommonRoadEpisode
from cormcts_ros.worlds.commonroad.traffic import (
    DEFAULT_INTERACTION_MARGIN_MPS2,
    RecordedTraffic,
    TrafficMode,
    ZipperParams,
)
from cormcts_ros.worlds.sim.config import WorldConfig
from cormcts_ros.worlds.sim.controller import EgoController
from cormcts_ros.worlds.sim.world import World


@dataclass(frozen=True)
class EgoPose:
    """The ego at one time step, in the world frame."""

    time_step: int
    x_m: float
    y_m: float
    yaw_rad: float
    speed_mps: float
    s_m: float
    d_m: float
    lateral_speed_mps: float
    changing_lane: bool


@dataclass
class PoseLog:
    """World poses of the ego and of every present vehicle, per time step."""

    ego: list[EgoPose] = field(default_factory=list)
    # per time step: {vehicle id: (x, y, yaw, length, width, s, d, lateral speed)}
    vehicles: list[dict[int, tuple[float, ...]]] = field(default_factory=list)


class CommonRoadWorld(World):
    """One CommonRoad episode's world (module docstring)."""

    def __init__(
        self,
        episode: CommonRoadEpisode,
        config: WorldConfig | None = None,
        mode: TrafficMode = TrafficMode.REPLAY,
        interaction_margin_mps2: float = DEFAULT_INTERACTION_MARGIN_MPS2,
    ) -> None:
        config = dataclasses.replace(config or WorldConfig(), dt_s=episode.dt_s)
        super().__init__(episode.instance, config, np.random.default_rng(episode.seed))
        self.episode = episode
        self.frame = episode.route.frame
        self.ego = EgoController(
            self.road, config.controller, episode.ego_s_m, episode.ego_d_m, episode.ego_speed_mps
        )
        self.traffic = RecordedTraffic(
            episode.vehicles,
            self.frame,
            self.road,
            TrafficMode(mode),
            config.idm,
            episode.start_step,
            episode.dt_s,
            interaction_margin_mps2,
            ZipperParams(
                config.zipper_distance_m,
                config.zipper_yield_decel_mps2,
                config.mobil.min_gap_m,
                config.zipper_patience_s,
            ),
        )
        self.log = PoseLog()
        self.record_poses()

    @property
    def time_step(self) -> int:
        """The CommonRoad time step of now."""
        return self.episode.start_step + self.steps

    def ego_pose(self) -> EgoPose:
        e = self.ego
        x, y, road_yaw = self.frame.to_world(e.s_m, e.d_m)
        return EgoPose(
            self.time_step,
            float(x),
            float(y),
            float(road_yaw + e.heading_rad),
            float(np.hypot(e.speed_mps, e.lateral_speed_mps)),
            e.s_m,
            e.d_m,
            e.lateral_speed_mps,
            e.changing_lane,
        )

    def step(self):  # noqa: ANN201 - EpisodeOutcome, as the own world's
        outcome = super().step()
        self.record_poses()
        return outcome

    def record_poses(self) -> None:
        t = self.traffic
        self.log.ego.append(self.ego_pose())
        self.log.vehicles.append(
            {
                int(t.ids[i]): (
                    float(t.x_m[i]),
                    float(t.y_m[i]),
                    float(t.yaw_rad[i]),
                    float(t.length_m[i]),
                    float(t.width_m[i]),
                    float(t.s_m[i]),
                    float(t.d_m[i]),
                    float(t.lateral_speed_mps[i]),
                )
                for i in range(len(t))
            }
        )

    def reacts_to_ego(self, vehicle_id: int) -> bool:
        """Whether the recorded vehicle had become reactive (reactive mode, interacting)."""
        return vehicle_id in self.traffic.reactive_ids

    def other_since_lane_change_s(self, index: int) -> float:
        """Recorded vehicles' lane changes are not tracked: inf (not known)."""
        return math.inf

    def _collided(self) -> bool:
        """The ego's oriented box overlaps a vehicle's (the first one is remembered)."""
        t = self.traffic
        if len(t) == 0:
            return False
        pose = self.ego_pose()
        hits = boxes_overlap(
            pose.x_m,
            pose.y_m,
            pose.yaw_rad,
            self.config.ego_length_m,
            self.config.ego_width_m,
            t.x_m,
            t.y_m,
            t.yaw_rad,
            t.length_m,
            t.width_m,
        )
        if hits.any():
            self.collided_with = int(t.ids[np.flatnonzero(hits)[0]])
            return True
        return False
