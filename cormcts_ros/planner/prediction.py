"""Prediction of the other agents, shared by every node of a tree.

The agents are predicted without reacting to the ego (the paper's planner does not model
interaction), so their future depends on time only, not on the ego's maneuver sequence.
:class:`AgentForecast` therefore predicts each agent once per plan, on one time grid
(sample k at t = k * dt), lazily extended as the tree gets deeper; a node then reads a
slice. Cost: O(agents x samples) once, instead of once per node.

Models (``PredictionConfig.model``):
- ``constant_velocity``: each agent keeps its lane and speed (closed form).
- ``idm``: each agent follows the nearest agent ahead in its own lane with the
  Intelligent Driver Model (Treiber et al.), desired speed = its current speed x factor,
  integrated every IDM_SAMPLES_PER_STEP samples (the sample in between on the same
  constant-acceleration segment) by :func:`idm_extend`, shared math that the numba
  backend compiles.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from cormcts_ros.planner.backends.shared import jitable
from cormcts_ros.planner.config import PredictionConfig
from cormcts_ros.planner.road import Road
from cormcts_ros.planner.scene import AgentArrays, EgoState

IDM_MIN_GAP_FLOOR_M = 0.1  # [m] keeps the IDM interaction term finite when boxes touch
# [m/s] faster perceived speeds are clamped (a perception error, 360 km/h)
MAX_AGENT_SPEED_MPS = 100.0
INITIAL_CAPACITY = 64  # [samples] preallocated rows of the forecast, grown by doubling
IDM_SAMPLES_PER_STEP = 2  # IDM is integrated every 2 samples (0.5 s at the default 0.25 s)


def select_agents(agents: AgentArrays, ego: EgoState, config: PredictionConfig) -> AgentArrays:
    """The agents the planner considers: finite, within range, at most ``max_agents`` nearest.

    Cost is linear in the number of agents given (plus a partial sort).
    """
    if len(agents) == 0:
        return agents
    finite = (
        np.isfinite(agents.s_m)
        & np.isfinite(agents.d_m)
        & np.isfinite(agents.speed_mps)
        & np.isfinite(agents.length_m)
        & np.isfinite(agents.width_m)
    )
    ds = agents.s_m - ego.s_m
    keep = finite & (ds <= config.range_ahead_m) & (ds >= -config.range_behind_m)
    index = np.flatnonzero(keep)
    if index.size > config.max_agents:
        distance = np.abs(ds[index])
        index = index[np.argpartition(distance, config.max_agents - 1)[: config.max_agents]]
        index.sort()
    selected = agents.take(index)
    # Sanitise what cannot be predicted: no reversing, no absurd speeds, no degenerate boxes.
    return AgentArrays(
        selected.ids,
        selected.s_m,
        selected.d_m,
        np.clip(selected.speed_mps, 0.0, MAX_AGENT_SPEED_MPS),
        np.clip(selected.length_m, 0.5, 30.0),
        np.clip(selected.width_m, 0.3, 5.0),
    )


def with_cut_in_copies(
    agents: AgentArrays, road: Road, ego_lane: int, offset_m: float
) -> AgentArrays:
    """``agents`` plus a copy, in the ego's lane, of each agent cutting into it.

    An agent counts as cutting in when it is in a lane next to ``ego_lane`` and at least
    ``offset_m`` off that lane's centre toward the ego's lane (where the ego's lane exists). The
    forecast keeps every agent's lateral position, so without the copy a vehicle half-way into the
    ego's lane stays out of the ego's corridor for the whole prediction and the ego drives on at
    speed until it is fully in. The copy has the agent's id, s, speed and size, on the ego lane's
    centre; the original stays where it is, since which way the move ends is not known.
    ``offset_m`` <= 0: off.
    """
    if offset_m <= 0.0 or len(agents) == 0 or not 0 <= ego_lane < road.lane_count:
        return agents
    lanes = road.lane_index_array(agents.d_m)
    centres = road.lane_centers_d_m()
    toward_ego_m = (agents.d_m - centres[lanes]) * np.sign(centres[ego_lane] - centres[lanes])
    ego_lane_there = np.array(
        [road.lane_exists(ego_lane, float(s)) for s in agents.s_m], dtype=bool
    )
    cutting_in = (np.abs(lanes - ego_lane) == 1) & (toward_ego_m >= offset_m) & ego_lane_there
    if not cutting_in.any():
        return agents
    index = np.flatnonzero(cutting_in)
    copies = agents.take(index)
    return AgentArrays(
        np.concatenate([agents.ids, copies.ids]),
        np.concatenate([agents.s_m, copies.s_m]),
        np.concatenate([agents.d_m, np.full(index.size, centres[ego_lane])]),
        np.concatenate([agents.speed_mps, copies.speed_mps]),
        np.concatenate([agents.length_m, copies.length_m]),
        np.concatenate([agents.width_m, copies.width_m]),
    )


@jitable
def idm_extend(
    s,
    v,
    first: int,
    last: int,
    followers,
    leaders,
    half_gap_m,
    desired_mps,
    max_accel_mps2: float,
    min_gap_m: float,
    time_headway_s: float,
    delta: float,
    sqrt_ab: float,
    gap_floor_m: float,
    dt_s: float,
    samples_per_step: int,
) -> None:
    """Integrate rows ``first + 1 .. last`` of the IDM forecast (s, v) in place.

    Every ``samples_per_step`` samples the followers' speeds move by their IDM
    acceleration over the whole integration step (never below 0; the others keep their
    speed); the positions follow the trapezoid of the speeds, the sample in between lies
    on the same constant-acceleration segment.
    """
    step_s = samples_per_step * dt_s
    columns = s.shape[1]
    for k in range(first, last, samples_per_step):
        for j in range(columns):
            v[k + 2, j] = v[k, j]
        for i in range(followers.shape[0]):
            f, lead = followers[i], leaders[i]
            v_f = v[k, f]
            gap = max(s[k, lead] - s[k, f] - half_gap_m[i], gap_floor_m)
            s_star = min_gap_m + max(
                0.0, v_f * time_headway_s + v_f * (v_f - v[k, lead]) / sqrt_ab
            )
            free = 1.0 - (v_f / desired_mps[i]) ** delta
            ratio = s_star / gap
            v[k + 2, f] = max(v_f + max_accel_mps2 * (free - ratio * ratio) * step_s, 0.0)
        for j in range(columns):
            v[k + 1, j] = (v[k, j] + v[k + 2, j]) * 0.5
            s[k + 1, j] = s[k, j] + 0.5 * (v[k, j] + v[k + 1, j]) * dt_s
            s[k + 2, j] = s[k, j] + 0.5 * (v[k, j] + v[k + 2, j]) * step_s


class AgentForecast:
    """Predicted agent states on the global sample grid, extended on demand.

    Arrays have shape (samples + 1, agents); row 0 is the current state. ``extend`` is
    :func:`idm_extend` as the planner's backend runs it (plain or compiled).
    """

    def __init__(
        self,
        agents: AgentArrays,
        road: Road,
        config: PredictionConfig,
        dt_s: float,
        ego: EgoState | None = None,
        ego_length_m: float = 4.5,
        extend: Callable[..., None] = idm_extend,
    ) -> None:
        self.agents = agents
        self.dt_s = dt_s
        self._config = config
        self._extend = extend
        n = len(agents)
        # With IDM, agents behind the ego in its lane follow the ego, assumed to keep its
        # current speed (a path-independent stand-in, so the forecast stays shared by all
        # nodes): otherwise they would be predicted to drive through it. The ego is the
        # extra last column of the internal arrays; ``window`` returns the agents only.
        with_ego = ego is not None and config.model == "idm" and n > 0
        columns = n + 1 if with_ego else n
        self._n = n
        self._filled = 0  # predicted samples after the current state
        self._s = np.empty((INITIAL_CAPACITY, columns))
        self._v = np.empty((INITIAL_CAPACITY, columns))
        self._s[0, :n] = agents.s_m
        self._v[0, :n] = agents.speed_mps
        self.d_m = agents.d_m.copy()  # agents keep their lateral position
        self.half_length_m = 0.5 * agents.length_m
        self.half_width_m = 0.5 * agents.width_m
        all_s, all_d, all_half_length = agents.s_m, agents.d_m, self.half_length_m
        if with_ego:
            assert ego is not None
            self._s[0, n], self._v[0, n] = ego.s_m, max(ego.speed_mps, 0.0)
            all_s, all_d = np.append(agents.s_m, ego.s_m), np.append(agents.d_m, ego.d_m)
            all_half_length = np.append(self.half_length_m, 0.5 * ego_length_m)
        leader = (
            self._leaders(road, all_s, all_d) if config.model == "idm" else np.full(columns, -1)
        )
        if with_ego:
            leader[n] = -1  # the stand-in ego itself moves at constant speed
        # Only followers need integrating: an agent without a leader stays at its desired
        # speed (= its current speed), i.e. moves at constant velocity.
        self._followers = np.flatnonzero(leader >= 0)
        self._follower_leaders = leader[self._followers]
        self._follower_half_gap_m = (
            all_half_length[self._followers] + all_half_length[self._follower_leaders]
        )
        self._follower_desired_mps = np.maximum(
            self._v[0, self._followers] * config.idm_desired_speed_factor, 0.1
        )
        self._sqrt_ab = 2.0 * np.sqrt(config.idm_max_accel_mps2 * config.idm_comfort_decel_mps2)

    @staticmethod
    def _leaders(road: Road, s_m: np.ndarray, d_m: np.ndarray) -> np.ndarray:
        """Index of the nearest vehicle ahead in the same lane, -1 if none."""
        n = len(s_m)
        leader = np.full(n, -1, dtype=np.int64)
        if n < 2:
            return leader
        lanes = road.lane_index_array(d_m)
        order = np.lexsort((s_m, lanes))
        same_lane_next = lanes[order][1:] == lanes[order][:-1]
        leader[order[:-1][same_lane_next]] = order[1:][same_lane_next]
        return leader

    @property
    def samples(self) -> int:
        """Number of predicted samples after the current state."""
        return self._filled

    def ensure(self, samples: int) -> None:
        """Extend the prediction to at least ``samples`` samples."""
        if samples <= self._filled:
            return
        samples += samples % IDM_SAMPLES_PER_STEP  # whole integration steps
        if samples + 1 > self._s.shape[0]:
            capacity = max(samples + 1, 2 * self._s.shape[0])
            for name in ("_s", "_v"):
                grown = np.empty((capacity, getattr(self, name).shape[1]))
                grown[: self._filled + 1] = getattr(self, name)[: self._filled + 1]
                setattr(self, name, grown)
        c = self._config
        self._extend(
            self._s,
            self._v,
            self._filled,
            samples,
            self._followers,
            self._follower_leaders,
            self._follower_half_gap_m,
            self._follower_desired_mps,
            c.idm_max_accel_mps2,
            c.idm_min_gap_m,
            c.idm_time_headway_s,
            c.idm_delta,
            self._sqrt_ab,
            IDM_MIN_GAP_FLOOR_M,
            self.dt_s,
            IDM_SAMPLES_PER_STEP,
        )
        self._filled = samples

    @property
    def s_rows(self) -> np.ndarray:
        """The internal s array, (capacity, columns); rows 0..samples are valid. Read only."""
        return self._s

    @property
    def v_rows(self) -> np.ndarray:
        """The internal v array, like :attr:`s_rows`. Read only."""
        return self._v

    def window(self, first: int, last: int) -> tuple[np.ndarray, np.ndarray]:
        """(s, v) for samples ``first..last`` inclusive, shape (last - first + 1, agents)."""
        self.ensure(last)
        return self._s[first : last + 1, : self._n], self._v[first : last + 1, : self._n]
