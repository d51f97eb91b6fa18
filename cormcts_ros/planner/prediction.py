"""Prediction of the other agents, shared by every node of a tree.

The agents are predicted without reacting to the ego (the paper's planner does not model
interaction), so their future depends on time only, not on the ego's maneuver sequence.
:class:`AgentForecast` therefore predicts each agent once per plan, on one time grid
(sample k at t = k * dt), lazily extended as the tree gets deeper; a node then reads a
slice. Cost: O(agents x samples) once, instead of once per node.

Models (``PredictionConfig.model``):
- ``constant_velocity``: each agent keeps its lane and speed (closed form).
- ``idm``: each agent follows the nearest agent ahead in its own lane with the
  Intelligent Driver Model (Treiber et al.), desired speed = its current speed x factor.
  Vectorised over agents; the only Python loop is over time samples.
"""

from __future__ import annotations

import numpy as np

from .config import PredictionConfig
from .road import Road
from .scene import AgentArrays, EgoState

IDM_MIN_GAP_FLOOR_M = 0.1  # [m] keeps the IDM interaction term finite when boxes touch


def select_agents(agents: AgentArrays, ego: EgoState, config: PredictionConfig) -> AgentArrays:
    """The agents the planner considers: finite, within range, at most ``max_agents`` nearest.

    Cost is linear in the number of agents given (plus a partial sort).
    """
    if len(agents) == 0:
        return agents
    finite = (np.isfinite(agents.s_m) & np.isfinite(agents.d_m) & np.isfinite(agents.speed_mps)
              & np.isfinite(agents.length_m) & np.isfinite(agents.width_m))
    ds = agents.s_m - ego.s_m
    keep = finite & (ds <= config.range_ahead_m) & (ds >= -config.range_behind_m)
    index = np.flatnonzero(keep)
    if index.size > config.max_agents:
        distance = np.abs(ds[index])
        index = index[np.argpartition(distance, config.max_agents - 1)[: config.max_agents]]
        index.sort()
    selected = agents.take(index)
    # Sanitise what cannot be predicted: no reversing, no degenerate boxes.
    return AgentArrays(selected.ids, selected.s_m, selected.d_m, np.maximum(selected.speed_mps, 0.0),
                       np.clip(selected.length_m, 0.5, 30.0), np.clip(selected.width_m, 0.3, 5.0))


class AgentForecast:
    """Predicted agent states on the global sample grid, extended on demand.

    Arrays have shape (samples + 1, agents); row 0 is the current state.
    """

    def __init__(self, agents: AgentArrays, road: Road, config: PredictionConfig, dt_s: float) -> None:
        self.agents = agents
        self.dt_s = dt_s
        self._config = config
        n = len(agents)
        self._s = [agents.s_m.copy()]
        self._v = [agents.speed_mps.copy()]
        self.d_m = agents.d_m.copy()  # agents keep their lateral position
        self.half_length_m = 0.5 * agents.length_m
        self.half_width_m = 0.5 * agents.width_m
        self._leader = self._leaders(road) if config.model == "idm" else np.full(n, -1)
        self._has_leader = self._leader >= 0
        self._leader_index = np.where(self._has_leader, self._leader, 0)
        self._desired_mps = np.maximum(agents.speed_mps * config.idm_desired_speed_factor, 0.1)
        self._s_cache = np.vstack(self._s)
        self._v_cache = np.vstack(self._v)

    def _leaders(self, road: Road) -> np.ndarray:
        """Index of the nearest agent ahead in the same lane, -1 if none."""
        n = len(self.agents)
        leader = np.full(n, -1, dtype=np.int64)
        if n < 2:
            return leader
        lanes = road.lane_index_array(self.agents.d_m)
        order = np.lexsort((self.agents.s_m, lanes))
        same_lane_next = lanes[order][1:] == lanes[order][:-1]
        leader[order[:-1][same_lane_next]] = order[1:][same_lane_next]
        return leader

    @property
    def samples(self) -> int:
        """Number of predicted samples after the current state."""
        return len(self._s) - 1

    def ensure(self, samples: int) -> None:
        """Extend the prediction to at least ``samples`` samples."""
        if samples <= self.samples:
            return
        while self.samples < samples:
            s, v = self._s[-1], self._v[-1]
            if self._config.model == "idm" and len(s):
                acc = self._idm_accel(s, v)
            else:
                acc = np.zeros_like(v)
            v_next = np.maximum(v + acc * self.dt_s, 0.0)
            # exact position update for piecewise-constant acceleration, without reversing
            self._s.append(s + 0.5 * (v + v_next) * self.dt_s)
            self._v.append(v_next)
        self._s_cache = np.vstack(self._s)
        self._v_cache = np.vstack(self._v)

    def _idm_accel(self, s: np.ndarray, v: np.ndarray) -> np.ndarray:
        c = self._config
        free = 1.0 - (v / self._desired_mps) ** c.idm_delta
        lead = self._leader_index
        gap = s[lead] - s - self.half_length_m[lead] - self.half_length_m
        gap = np.maximum(gap, IDM_MIN_GAP_FLOOR_M)
        dv = v - v[lead]
        s_star = c.idm_min_gap_m + np.maximum(
            0.0, v * c.idm_time_headway_s + v * dv / (2.0 * np.sqrt(c.idm_max_accel_mps2 * c.idm_comfort_decel_mps2)))
        interaction = np.where(self._has_leader, (s_star / gap) ** 2, 0.0)
        return c.idm_max_accel_mps2 * (free - interaction)

    def window(self, first: int, last: int) -> tuple[np.ndarray, np.ndarray]:
        """(s, v) for samples ``first..last`` inclusive, shape (last - first + 1, agents)."""
        self.ensure(last)
        return self._s_cache[first: last + 1], self._v_cache[first: last + 1]
