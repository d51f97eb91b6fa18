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

import math
from typing import Callable, NamedTuple

import numpy as np

from cormcts_ros.planner.backends.shared import jitable
from cormcts_ros.planner.config import GapAcceptanceConfig, PredictionConfig
from cormcts_ros.planner.gap_acceptance import NO_YIELDING, TargetLaneGaps, target_lane_gaps
from cormcts_ros.planner.road import Road
from cormcts_ros.planner.scene import AgentArrays, EgoState
from cormcts_ros.planner.step_tables import agent_table

IDM_MIN_GAP_FLOOR_M = 0.1  # [m] keeps the IDM interaction term finite when boxes touch
# [m/s] faster perceived speeds are clamped (a perception error, 360 km/h)
MAX_AGENT_SPEED_MPS = 100.0
# [m/s] faster perceived lateral speeds are clamped (no car moves sideways faster)
MAX_AGENT_LATERAL_SPEED_MPS = 5.0
MAX_AGENT_HEADING_RAD = 1.0  # [rad] larger headings off the road direction are clamped
PERSISTENCE_TOLERANCE_S = 1e-6  # [s] rounding of cycle times does not cost a cycle
MERGE_END_MARGIN_M = 5.0  # [m] a merger is in the continuing lane this far before its lane ends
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
        _finite_clipped(selected.heading_rad, MAX_AGENT_HEADING_RAD),
        _finite_clipped(selected.lateral_speed_mps, MAX_AGENT_LATERAL_SPEED_MPS),
    )


def _finite_clipped(values: np.ndarray, bound: float) -> np.ndarray:
    """``values`` clipped to [-bound, bound]; unknown (non-finite) values become 0 (no motion)."""
    return np.clip(np.where(np.isfinite(values), values, 0.0), -bound, bound)


def cutting_in(
    agents: AgentArrays, road: Road, ego_lane: int, config: PredictionConfig
) -> np.ndarray:
    """Which agents are seen moving into the ego's lane now (before persistence).

    An agent in a lane next to ``ego_lane`` (where the ego's lane exists at its s) whose
    lateral speed toward the ego's lane is at least ``cut_in_lateral_speed_mps`` and whose box
    reaches the ego's lane within ``cut_in_horizon_s`` at that speed (or already does). The
    lateral speed is the measured one; where a source measures none (0) it is
    speed x sin(heading). A vehicle off its lane centre but not moving sideways is not cutting in.
    """
    none = np.zeros(len(agents), dtype=bool)
    threshold = config.cut_in_lateral_speed_mps
    if threshold <= 0.0 or len(agents) == 0 or not 0 <= ego_lane < road.lane_count:
        return none
    lanes = road.lane_index_array(agents.d_m)
    centres = road.lane_centers_d_m()
    toward = np.sign(centres[ego_lane] - centres[lanes])
    lateral_mps = np.where(
        agents.lateral_speed_mps != 0.0,
        agents.lateral_speed_mps,
        agents.speed_mps * np.sin(agents.heading_rad),
    )
    toward_mps = toward * lateral_mps
    half_lane_m = 0.5 * np.array([lane.width_m for lane in road.lanes])[lanes]
    # distance the agent's near edge still has to cover to the boundary with the ego's lane
    to_boundary_m = half_lane_m - toward * (agents.d_m - centres[lanes]) - 0.5 * agents.width_m
    arrival_s = np.maximum(to_boundary_m, 0.0) / np.maximum(toward_mps, 1e-9)
    ego_lane_there = np.array(
        [road.lane_exists(ego_lane, float(s)) for s in agents.s_m], dtype=bool
    )
    return (
        (np.abs(lanes - ego_lane) == 1)
        & (toward_mps >= threshold)
        & (arrival_s <= config.cut_in_horizon_s)
        & ego_lane_there
    )


class CutInTracker:
    """Persistence of cut-ins across plans: an agent counts once it has been seen cutting in
    (:func:`cutting_in`) for ``cut_in_persistence_s`` without a break.

    Kept by a planner between cycles; without a time (``now_s`` None) every sighting counts
    at once.
    """

    def __init__(self, persistence_s: float) -> None:
        self.persistence_s = persistence_s
        self._since_s: dict[int, float] = {}

    def confirm(self, ids: np.ndarray, seen: np.ndarray, now_s: float | None) -> np.ndarray:
        """The agents of ``seen`` (a mask over ``ids``) that have been cutting in long enough."""
        if now_s is None or self.persistence_s <= 0.0:
            return seen
        confirmed = np.zeros(seen.shape, dtype=bool)
        since_s: dict[int, float] = {}  # agents not seen now start again when seen next
        for k in np.flatnonzero(seen):
            agent_id = int(ids[k])
            first_s = min(self._since_s.get(agent_id, now_s), now_s)  # a time jump back restarts
            since_s[agent_id] = first_s
            confirmed[k] = now_s - first_s >= self.persistence_s - PERSISTENCE_TOLERANCE_S
        self._since_s = since_s
        return confirmed

    def reset(self) -> None:
        self._since_s = {}


def with_cut_in_copies(
    agents: AgentArrays, road: Road, ego_lane: int, cutting_in_mask: np.ndarray
) -> AgentArrays:
    """``agents`` plus a copy, in the ego's lane, of each agent cutting into it.

    The forecast keeps every agent's lateral position, so without the copy a vehicle moving
    into the ego's lane stays out of the ego's corridor for the whole prediction and the ego
    drives on at speed until it is fully in. The copy has the agent's id, s, speed and size,
    on the ego lane's centre; the original stays where it is, since which way the move ends
    is not known.
    """
    index = np.flatnonzero(cutting_in_mask)
    return with_copies(agents, index, np.full(index.size, road.lane_center_d_m(ego_lane)))


def with_copies(agents: AgentArrays, index: np.ndarray, d_m: np.ndarray) -> AgentArrays:
    """``agents`` plus a copy of the agents at ``index`` at lateral positions ``d_m`` (same id,
    s, speed and size; no lateral motion: the copy stands for where the move ends)."""
    if index.size == 0:
        return agents
    copies = agents.take(index)
    zeros = np.zeros(index.size)
    return AgentArrays(
        np.concatenate([agents.ids, copies.ids]),
        np.concatenate([agents.s_m, copies.s_m]),
        np.concatenate([agents.d_m, d_m]),
        np.concatenate([agents.speed_mps, copies.speed_mps]),
        np.concatenate([agents.length_m, copies.length_m]),
        np.concatenate([agents.width_m, copies.width_m]),
        np.concatenate([agents.heading_rad, zeros]),
        np.concatenate([agents.lateral_speed_mps, zeros]),
    )


class PredictedMerges(NamedTuple):
    """Agents predicted to merge out of an ending lane (:func:`predict_merges`)."""

    index: np.ndarray  # into the agents given
    target_d_m: np.ndarray  # centre of the lane each merges into
    from_sample: np.ndarray  # forecast sample at which each is in that lane


def predict_merges(
    agents: AgentArrays,
    road: Road,
    ego: EgoState,
    ego_length_m: float,
    ego_width_m: float,
    lateral_margin_m: float,
    gap: GapAcceptanceConfig,
    dt_s: float,
    samples: int,
) -> PredictedMerges:
    """When vehicles in a lane that ends merge into the neighbouring lane toward the lane that
    continues.

    Each such vehicle is assumed to take the first gap the gap model accepts (the same model
    the ego's lane changes are judged by), with everyone at constant speed (the ego too), and
    to be in the new lane ``MERGE_END_MARGIN_M`` before its lane's end at the latest, gap or
    not (a forced merge), checked every ``IDM_SAMPLES_PER_STEP`` samples up to ``samples``.
    Vehicles that neither find a gap nor reach the end within that horizon are not merging.
    """
    found: list[tuple[int, float, int]] = []
    if len(agents) == 0:
        return _merges(found)
    lanes = road.lane_index_array(agents.d_m)
    all_s = np.append(agents.s_m, ego.s_m)
    all_v = np.append(agents.speed_mps, max(ego.speed_mps, 0.0))
    all_d = np.append(agents.d_m, ego.d_m)
    all_length = np.append(agents.length_m, ego_length_m)
    all_width = np.append(agents.width_m, ego_width_m)
    for i in range(len(agents)):
        lane, s_i = int(lanes[i]), float(agents.s_m[i])
        end_m = road.lane_end_s_m(lane)
        if not (math.isfinite(end_m) and s_i <= end_m):
            continue
        continuing = road.continuing_lane_toward(lane, s_i)
        if continuing is None:
            continue
        target = lane + (1 if continuing > lane else -1)
        target_d_m = road.lane_center_d_m(target)
        half_width_sum_m = 0.5 * (all_width + all_width[i])
        table = agent_table(
            all_d,
            0.5 * (all_length + all_length[i]),
            half_width_sum_m,
            half_width_sum_m + lateral_margin_m,
        )
        table["corridor_m"][i] = -1.0  # not its own neighbour
        for k in range(0, samples + 1, IDM_SAMPLES_PER_STEP):
            s_k = all_s + all_v * (k * dt_s)
            if s_k[i] + 0.5 * all_length[i] >= end_m - MERGE_END_MARGIN_M:
                found.append((i, target_d_m, k))  # forced: at the end at the latest
                break
            gaps = TargetLaneGaps(
                *target_lane_gaps(
                    float(s_k[i]),
                    float(all_v[i]),
                    target_d_m,
                    s_k,
                    all_v,
                    table,
                    0,
                    gap.follower_reaction_s,
                    gap.follower_decel_mps2,
                    gap.ego_reaction_s,
                    gap.ego_decel_mps2,
                    gap.time_gap_s,
                    gap.min_gap_m,
                    NO_YIELDING,
                )
            )
            if gaps.acceptable:
                found.append((i, target_d_m, k))
                break
    return _merges(found)


def _merges(found: list[tuple[int, float, int]]) -> PredictedMerges:
    return PredictedMerges(
        np.array([f[0] for f in found], dtype=np.int64),
        np.array([f[1] for f in found], dtype=float),
        np.array([f[2] for f in found], dtype=np.int64),
    )


def with_merge_copies(agents: AgentArrays, merges: PredictedMerges) -> AgentArrays:
    """``agents`` plus a copy of each merging agent on the centre of the lane it merges into
    (it counts from ``merges.from_sample``; the original stays)."""
    return with_copies(agents, merges.index, merges.target_d_m)


@jitable
def idm_extend(
    s,
    v,
    first: int,
    last: int,
    followers,
    leaders,
    early_leaders,
    switch_samples,
    half_gap_m,
    early_half_gap_m,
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
    on the same constant-acceleration segment. Follower ``i`` follows ``early_leaders[i]``
    (-1: nobody, the free road) before sample ``switch_samples[i]``, ``leaders[i]`` from
    then on.
    """
    step_s = samples_per_step * dt_s
    columns = s.shape[1]
    for k in range(first, last, samples_per_step):
        for j in range(columns):
            v[k + 2, j] = v[k, j]
        for i in range(followers.shape[0]):
            f, lead, half_gap = followers[i], leaders[i], half_gap_m[i]
            if k < switch_samples[i]:
                lead, half_gap = early_leaders[i], early_half_gap_m[i]
            v_f = v[k, f]
            ratio = 0.0
            if lead >= 0:
                gap = max(s[k, lead] - s[k, f] - half_gap, gap_floor_m)
                s_star = min_gap_m + max(
                    0.0, v_f * time_headway_s + v_f * (v_f - v[k, lead]) / sqrt_ab
                )
                ratio = s_star / gap
            free = 1.0 - (v_f / desired_mps[i]) ** delta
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
        unaware_until_sample: np.ndarray | None = None,
    ) -> None:
        """``unaware_until_sample`` (per agent, None: all 0): an agent that would follow the
        ego follows its own leader until then (a new follower under the rear guard)."""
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
        early = leader.copy()  # the leader before the switch (see idm_extend)
        switch = np.zeros(columns, dtype=np.int64)
        if with_ego:
            leader[n] = early[n] = -1  # the stand-in ego itself moves at constant speed
            if unaware_until_sample is not None:
                blind = np.flatnonzero((leader[:n] == n) & (unaware_until_sample > 0))
                if blind.size:
                    own = self._leaders(road, agents.s_m, agents.d_m)
                    early[blind], switch[blind] = own[blind], unaware_until_sample[blind]
        # Only followers need integrating: an agent without a leader stays at its desired
        # speed (= its current speed), i.e. moves at constant velocity.
        self._followers = np.flatnonzero(leader >= 0)
        self._follower_leaders = leader[self._followers]
        self._follower_early_leaders = early[self._followers]
        self._follower_switch_samples = switch[self._followers]
        self._follower_half_gap_m = (
            all_half_length[self._followers] + all_half_length[self._follower_leaders]
        )
        self._follower_early_half_gap_m = all_half_length[self._followers] + np.where(
            self._follower_early_leaders >= 0, all_half_length[self._follower_early_leaders], 0.0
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
            self._follower_early_leaders,
            self._follower_switch_samples,
            self._follower_half_gap_m,
            self._follower_early_half_gap_m,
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
