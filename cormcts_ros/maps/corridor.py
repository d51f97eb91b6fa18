"""The road along one leg of a route: cross-sections, lanes, a base line and branches.

A **leg** is the part of a route that stays on one road; it ends where the route leaves
through a lanelet that branches off (an exit, a turn). Its **corridor** is built once:

- **cross-sections**: side-by-side lanelets, right to left: a seed lanelet and the
  neighbours reachable from it by lane changes the routing graph allows (``left`` /
  ``right``); neighbours across a line that forbids the change (``adjacentLeft`` /
  ``adjacentRight``) are recorded as blocked, not as lanes. Neighbouring lanelets share
  their bound in Lanelet2, so a cross-section's lanelets span the same stretch.
- the next seed is the successor that keeps going: no ``turn_direction`` left/right, the
  smallest heading change against the current curvature over the first 20 m; the route's
  own successor wins when it is as straight (within 0.05 rad), so the corridor follows the
  route until the route branches off, and continues on the main road past that point.
- **chains** (lanes): lanelets of consecutive cross-sections linked by successors; a
  chain starts where a lanelet has no predecessor in the previous cross-section and ends
  where none of its successors is in the next one (a lane drop, a merge, a branch).
- the **base line**: the centre line of one chain (the one that keeps going longest),
  switching to a neighbour only where it ends, shifted by the measured gap there so the
  line stays continuous; stations ``S`` [m] are its arc length from the corridor's start.
  Every chain has a nominal lateral offset from it (its mean ``d``).
- **branches**: successors that leave the corridor. Right, untagged: an exit (a chain
  that begins beside a lane and leaves is a deceleration lane: the exit's window is its
  extent; otherwise the window is the FORK_WINDOW_M before the fork); ``turn_direction``
  left: a left turn with its stop line at the fork; right: a right turn (an exit window).

Pure numpy on top of :class:`~cormcts_ros.maps.lanelet2_map.LoadedMap` (no rclpy).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from cormcts_ros.maps.lanelet2_map import HEADING_PROBE_M, LoadedMap, MapError, wrap_rad
from cormcts_ros.planner.reference_line import ReferenceLine

STRAIGHT_TOLERANCE_RAD = 0.05  # [rad] successors this close to the straightest are "straight"
FORK_WINDOW_M = 10.0  # [m] a fork's exit window: this stretch before the fork
MIN_POLYLINE_GAP_M = 0.5  # [m] closer base-line points are merged (no spline wiggles)
BASE_SPACING_M = 1.0  # [m] sample spacing of the base line
NEWTON_STEPS = 6  # [-] station refinement steps from a chord-length guess
MAX_NEWTON_STEP_M = 10.0  # [m]
NEWTON_DONE_M = 1e-9  # [m] a step this small ends the refinement
OFFSET_PROBES = 5  # [-] centre-line points per lanelet whose d gives a chain's offset
TURN_LEFT, TURN_RIGHT, STRAIGHT = "left", "right", "straight"  # turn_direction values
EXIT, LEFT_TURN, RIGHT_TURN, LEFT_BRANCH = "exit", "turn_left", "turn_right", "left_branch"


@dataclass(frozen=True)
class Section:
    """Side-by-side lanelets (right to left) over the base stations [start_s_m, end_s_m]."""

    lanelet_ids: tuple[int, ...]
    blocked_ids: tuple[int, ...]  # same-direction neighbours a lane change may not enter
    start_s_m: float = 0.0
    end_s_m: float = 0.0


@dataclass
class Chain:
    """One lane along the corridor: a lanelet per section from ``first_section``."""

    chain_id: int
    first_section: int
    lanelet_ids: list[int] = field(default_factory=list)
    offset_m: float = 0.0  # [m] nominal d from the base line (left positive)
    widths_m: list[float] = field(default_factory=list)  # [m] mean width per lanelet
    speed_limits_mps: list[float] = field(default_factory=list)  # [m/s] per lanelet
    is_exit_lane: bool = False  # a deceleration lane: an exit's window, not a lane

    @property
    def last_section(self) -> int:
        return self.first_section + len(self.lanelet_ids) - 1

    def lanelet_in(self, section: int) -> int | None:
        k = section - self.first_section
        return self.lanelet_ids[k] if 0 <= k < len(self.lanelet_ids) else None


@dataclass(frozen=True)
class Branch:
    """A lanelet that leaves the corridor from a chain's lanelet."""

    chain_id: int  # the chain it leaves from
    section: int
    fork_s_m: float  # [m] base station where it leaves (end of the section)
    from_id: int
    to_id: int
    kind: str  # EXIT | LEFT_TURN | RIGHT_TURN | LEFT_BRANCH | STRAIGHT
    from_chain_id: int  # the lane the mission must be in (the exit lane's left lane)
    window_start_s_m: float  # [m] base stations where it can be entered
    window_end_s_m: float


@dataclass
class Corridor:
    """The road of one leg (see the module docstring)."""

    line: ReferenceLine
    sections: list[Section]
    chains: list[Chain]
    branches: list[Branch]
    departure: Branch | None  # where the route leaves (None: it ends on this road)
    route_ids: tuple[int, ...]  # the route lanelets of this leg
    next_route_index: int | None  # index in the route where the next leg starts
    closed_end: bool  # the map ends here (lanes that reach the end end there)
    chain_at: list[dict[int, int]]  # per section: lanelet id -> chain id

    def section_index(self, s_m: float) -> int:
        """Index of the section containing base station ``s_m`` (clamped)."""
        starts = self._starts
        return min(max(bisect.bisect_right(starts, s_m) - 1, 0), len(starts) - 1)

    def __post_init__(self) -> None:
        self._starts = [section.start_s_m for section in self.sections]


SectionIds = tuple[tuple[int, ...], tuple[int, ...]]  # (lanelets right to left, blocked)


# --- building ---------------------------------------------------------------------------


def build_corridor(
    loaded: LoadedMap, route_ids: Sequence[int], start_index: int, margin_m: float
) -> Corridor:
    """The corridor of the leg starting at ``route_ids[start_index]``, extended
    ``margin_m`` behind it and past its end (or the route's departure)."""
    route = list(route_ids)
    walk = _walk_back(loaded, route, start_index, margin_m)
    departure_at, next_index, closed_end = _walk_forward(
        loaded, route, start_index, margin_m, walk
    )
    chains, chain_at = _link_chains(loaded, walk)
    spine = _spine_chains(chains, chain_at, walk)
    points, offsets, guesses = _base_polyline(loaded, chains, spine)
    line = ReferenceLine.from_polyline(_thin(points), 0.0, BASE_SPACING_M)
    sections = _stations(loaded, line, walk, chains, spine, offsets, guesses)
    _chain_offsets(loaded, line, sections, chains)
    branches = _branches(loaded, sections, chains, chain_at)
    departure = None
    if departure_at is not None:
        from_id, to_id = departure_at
        departure = next((b for b in branches if b.from_id == from_id and b.to_id == to_id), None)
    leg_end = next_index if next_index is not None else len(route)
    return Corridor(
        line,
        sections,
        chains,
        branches,
        departure,
        tuple(route[start_index:leg_end]),
        next_index,
        closed_end,
        chain_at,
    )


def cross_section(loaded: LoadedMap, seed_id: int) -> SectionIds:
    """(lanelets right to left reachable from the seed by allowed lane changes, blocked
    neighbours beyond them)."""
    rights: list[int] = []
    lefts: list[int] = []
    blocked: list[int] = []
    for side, out in (("right", rights), ("left", lefts)):
        current = seed_id
        while True:
            neighbour = loaded.lane_change_neighbour(current, side)
            if neighbour is None or neighbour in out or neighbour == seed_id:
                adjacent = loaded.adjacent_neighbour(current, side)
                if adjacent is not None:
                    blocked.append(adjacent)
                break
            out.append(neighbour)
            current = neighbour
    return tuple(rights[::-1]) + (seed_id,) + tuple(lefts), tuple(blocked)


def _walk_back(
    loaded: LoadedMap, route: list[int], start: int, margin_m: float
) -> list[SectionIds]:
    """Cross-sections from ``margin_m`` behind the leg's first lanelet up to (not
    including) it, in driving order; the route's earlier lanelets are preferred."""
    seed = route[start]
    on_route = set(route[:start])
    back: list[SectionIds] = []
    seen = {seed}
    section = cross_section(loaded, seed)
    behind_m = 0.0
    while behind_m < margin_m:
        candidates = [(p, x) for x in section[0] for p in loaded.predecessors(x)]
        if not candidates:
            break  # the map begins here
        previous = _choose(loaded, candidates, on_route, seed, backward=True)
        section = cross_section(loaded, previous)
        if seen & set(section[0]):
            break  # a loop
        seen.update(section[0])
        back.append(section)
        behind_m += loaded.geometry(previous).length_m
        seed = previous
    return back[::-1]


def _walk_forward(
    loaded: LoadedMap, route: list[int], start: int, margin_m: float, walk: list[SectionIds]
) -> tuple[tuple[int, int] | None, int | None, bool]:
    """Append cross-sections from the leg's first lanelet on; returns (departure (from, to)
    lanelet ids, route index of the next leg, whether the map ends)."""
    seed, index = route[start], start
    departure: tuple[int, int] | None = None
    seen: set[int] = set()
    past_route_m = 0.0
    while True:
        section = cross_section(loaded, seed)
        if seen & set(section[0]):
            return departure, _next_leg(departure, index), False  # a loop: stop here
        seen.update(section[0])
        walk.append(section)
        if departure is None:
            while index < len(route) and route[index] in section[0]:
                index += 1
        route_next = route[index] if departure is None and index < len(route) else None
        if route_next is None:
            past_route_m += loaded.geometry(seed).length_m
            if past_route_m >= margin_m:
                return departure, _next_leg(departure, index), False
        candidates = [(y, x) for x in section[0] for y in loaded.successors(x)]
        if not candidates:
            if route_next is not None:
                raise MapError(f"route: lanelet {route_next} cannot be reached on the map")
            return departure, _next_leg(departure, index), True
        preferred = {route_next} if route_next is not None else set()
        chosen = _choose(loaded, candidates, preferred, seed, backward=False)
        if route_next is not None and route_next not in cross_section(loaded, chosen)[0]:
            if loaded.relation(route[index - 1], route_next) != "Successor":
                raise MapError(
                    f"route: lanelet {route_next} does not follow {route[index - 1]} here"
                )
            departure = (route[index - 1], route_next)  # the route branches off here
        seed = chosen


def _next_leg(departure: tuple[int, int] | None, index: int) -> int | None:
    """Route index where the next leg starts (at the departure's target), if any."""
    return index if departure is not None else None


def _choose(
    loaded: LoadedMap,
    candidates: list[tuple[int, int]],
    preferred: set,
    seed: int,
    backward: bool,
) -> int:
    """The candidate (next, from) that keeps going: untagged or straight first, then the
    smallest heading change; among those as straight: preferred ids, then the seed's."""
    scored = []
    for nxt, frm in candidates:
        turning = loaded.geometry(nxt).turn_direction in (TURN_LEFT, TURN_RIGHT)
        deviation = _deviation_rad(loaded, frm, nxt, backward)
        scored.append((int(turning), deviation, nxt, frm))
    best_turn = min(item[0] for item in scored)
    best_dev = min(item[1] for item in scored if item[0] == best_turn)
    straight = [
        item
        for item in scored
        if item[0] == best_turn and item[1] <= best_dev + STRAIGHT_TOLERANCE_RAD
    ]
    for item in straight:
        if item[2] in preferred:
            return item[2]
    for item in straight:
        if item[3] == seed:
            return item[2]
    return min(straight, key=lambda item: item[1])[2]


def _deviation_rad(loaded: LoadedMap, from_id: int, to_id: int, backward: bool) -> float:
    """|heading change into ``to_id`` over HEADING_PROBE_M minus what the current
    curvature predicts| (backward: from the start of ``from_id`` into a predecessor)."""
    if backward:
        here, there = loaded.geometry(from_id), loaded.geometry(to_id)
        probe = min(HEADING_PROBE_M, there.length_m)
        turn = wrap_rad(here.start_heading_rad - there.heading_at_rad(there.length_m - probe))
        return abs(turn - _start_curvature(here) * probe)
    here, there = loaded.geometry(from_id), loaded.geometry(to_id)
    probe = min(HEADING_PROBE_M, there.length_m)
    turn = wrap_rad(there.heading_at_rad(probe) - here.end_heading_rad)
    return abs(turn - here.end_curvature_per_m() * probe)


def _start_curvature(geometry) -> float:  # noqa: ANN001 - LaneletGeometry
    span = min(HEADING_PROBE_M, geometry.length_m)
    if span <= 0.0:
        return 0.0
    return wrap_rad(geometry.heading_at_rad(span) - geometry.start_heading_rad) / span


def _link_chains(
    loaded: LoadedMap, sections: list[SectionIds]
) -> tuple[list[Chain], list[dict[int, int]]]:
    """Chains of successor-linked lanelets through consecutive sections."""
    chains: list[Chain] = []
    chain_at: list[dict[int, int]] = []
    for k, (ids, _) in enumerate(sections):
        here: dict[int, int] = {}
        if k > 0:
            previous = chain_at[k - 1]
            claims: dict[int, list[tuple[float, int]]] = {}
            for x in sections[k - 1][0]:
                for y in loaded.successors(x):
                    if y in ids:
                        claims.setdefault(y, []).append(
                            (_deviation_rad(loaded, x, y, backward=False), x)
                        )
            used: set[int] = set()
            for y in ids:
                for _, x in sorted(claims.get(y, [])):
                    if x not in used:
                        used.add(x)
                        here[y] = previous[x]
                        chains[previous[x]].lanelet_ids.append(y)
                        break
        for y in ids:
            if y not in here:
                chain = Chain(len(chains), k, [y])
                chains.append(chain)
                here[y] = chain.chain_id
        chain_at.append(here)
    return chains, chain_at


def _spine_chains(
    chains: list[Chain],
    chain_at: list[dict[int, int]],
    sections: list[SectionIds],
) -> list[int]:
    """Per section, the chain the base line follows: kept while it lasts, then the chain
    carried on from the previous section that lasts longest (the nearest on ties)."""
    spine: list[int] = []
    current: int | None = None
    for k, (ids, _) in enumerate(sections):
        present = [chain_at[k][i] for i in ids]
        if current not in present:
            carried = [c for c in present if k > 0 and c in chain_at[k - 1].values()]
            old_pos = _position(current, chain_at[k - 1], sections[k - 1][0]) if k else 0
            current = min(
                carried or present,
                key=lambda c: (-chains[c].last_section, abs(present.index(c) - old_pos)),
            )
        spine.append(current)
    return spine


def _position(chain_id: int | None, at: dict[int, int], ids: tuple[int, ...]) -> int:
    for pos, lanelet_id in enumerate(ids):
        if at[lanelet_id] == chain_id:
            return pos
    return 0


def _left_normals(points: np.ndarray) -> np.ndarray:
    tangent = np.gradient(points, axis=0)
    tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-12)[:, None]
    return np.column_stack((-tangent[:, 1], tangent[:, 0]))


def _base_polyline(
    loaded: LoadedMap, chains: list[Chain], spine: list[int]
) -> tuple[np.ndarray, list[float], list[float]]:
    """Spine centre lines, each shifted right by the cumulative gap of the spine switches
    before it; returns (points, offset per section, chord-length station of each section's
    start and of the end)."""
    pieces: list[np.ndarray] = []
    offsets: list[float] = []
    guesses: list[float] = [0.0]
    offset = 0.0
    for k, chain_id in enumerate(spine):
        lanelet_id = chains[chain_id].lanelet_in(k)
        if k > 0 and chain_id != spine[k - 1]:
            offset += _switch_gap_m(loaded, chains, spine[k - 1], chain_id, k)
        center = loaded.geometry(lanelet_id).centerline_m
        shifted = center - offset * _left_normals(center)
        pieces.append(shifted if k == 0 else shifted[1:])
        offsets.append(offset)
        guesses.append(guesses[-1] + float(np.hypot(*np.diff(shifted, axis=0).T).sum()))
    return np.concatenate(pieces), offsets, guesses


def _switch_gap_m(loaded: LoadedMap, chains: list[Chain], old: int, new: int, k: int) -> float:
    """Lateral distance (left positive) of the new spine chain from the old one where the
    old one ends (end of section k - 1)."""
    old_id = chains[old].lanelet_in(k - 1)
    new_id = chains[new].lanelet_in(k - 1)
    a = loaded.geometry(old_id)
    if new_id is None:  # the new chain starts here: compare with its first point
        q = loaded.geometry(chains[new].lanelet_in(k)).centerline_m[0]
    else:
        q = loaded.geometry(new_id).centerline_m[-1]
    p, heading = a.centerline_m[-1], a.end_heading_rad
    return float(-math.sin(heading) * (q[0] - p[0]) + math.cos(heading) * (q[1] - p[1]))


def _thin(points: np.ndarray) -> np.ndarray:
    """Drop points closer than MIN_POLYLINE_GAP_M to the last kept one (keep the end)."""
    kept = [points[0]]
    for point in points[1:-1]:
        if math.hypot(point[0] - kept[-1][0], point[1] - kept[-1][1]) >= MIN_POLYLINE_GAP_M:
            kept.append(point)
    last = points[-1]
    if math.hypot(last[0] - kept[-1][0], last[1] - kept[-1][1]) < MIN_POLYLINE_GAP_M:
        kept[-1] = last
    else:
        kept.append(last)
    return np.asarray(kept)


def refine_stations(
    line: ReferenceLine, x_m: np.ndarray, y_m: np.ndarray, guess_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(s, d) of points on ``line`` by Newton steps from station guesses (a local
    projection: no search over the whole line)."""
    s = np.array(guess_m, dtype=float)
    for _ in range(NEWTON_STEPS):
        px, py, heading, curvature = line.evaluate(s)
        c, sn = np.cos(heading), np.sin(heading)
        ex, ey = x_m - px, y_m - py
        lateral = ey * c - ex * sn
        slope = np.maximum(1.0 - curvature * lateral, 0.1)
        s = s + np.clip((ex * c + ey * sn) / slope, -MAX_NEWTON_STEP_M, MAX_NEWTON_STEP_M)
    px, py, heading, _ = line.evaluate(s)
    return s, (y_m - py) * np.cos(heading) - (x_m - px) * np.sin(heading)


def refine_station_scalar(
    line: ReferenceLine, x_m: float, y_m: float, guess_m: float
) -> tuple[float, float]:
    """:func:`refine_stations` for one point, in plain floats."""
    s = guess_m
    for _ in range(NEWTON_STEPS):
        px, py, heading, curvature = line.evaluate_scalar(s)
        c, sn = math.cos(heading), math.sin(heading)
        ex, ey = x_m - px, y_m - py
        slope = max(1.0 - curvature * (ey * c - ex * sn), 0.1)
        step = min(max((ex * c + ey * sn) / slope, -MAX_NEWTON_STEP_M), MAX_NEWTON_STEP_M)
        s += step
        if abs(step) < NEWTON_DONE_M:
            break
    px, py, heading, _ = line.evaluate_scalar(s)
    return s, (y_m - py) * math.cos(heading) - (x_m - px) * math.sin(heading)


def _stations(
    loaded: LoadedMap,
    line: ReferenceLine,
    raw: list[SectionIds],
    chains: list[Chain],
    spine: list[int],
    offsets: list[float],
    guesses: list[float],
) -> list[Section]:
    """Sections with the base stations of their start and end lines."""
    starts = []
    for k, chain_id in enumerate(spine):
        center = loaded.geometry(chains[chain_id].lanelet_in(k)).centerline_m
        starts.append(center[0] - offsets[k] * _left_normals(center)[0])
    last = loaded.geometry(chains[spine[-1]].lanelet_in(len(spine) - 1)).centerline_m
    starts.append(last[-1] - offsets[-1] * _left_normals(last)[-1])
    points = np.asarray(starts)
    s, _ = refine_stations(line, points[:, 0], points[:, 1], np.asarray(guesses))
    s[0], s[-1] = line.start_s_m, line.end_s_m
    s = np.maximum.accumulate(s)
    return [
        Section(ids, blocked, float(s[k]), float(s[k + 1])) for k, (ids, blocked) in enumerate(raw)
    ]


def _chain_offsets(
    loaded: LoadedMap, line: ReferenceLine, sections: list[Section], chains: list[Chain]
) -> None:
    """Each chain's nominal d (the mean d of OFFSET_PROBES centre-line points per lanelet),
    and its lanelets' widths and speed limits."""
    fractions = (np.arange(OFFSET_PROBES) + 0.5) / OFFSET_PROBES
    for chain in chains:
        xs, ys, guesses = [], [], []
        for k, lanelet_id in enumerate(chain.lanelet_ids, start=chain.first_section):
            center = loaded.geometry(lanelet_id).centerline_m
            at = np.clip((fractions * (len(center) - 1)).astype(int), 0, len(center) - 1)
            xs.append(center[at, 0])
            ys.append(center[at, 1])
            section = sections[k]
            guesses.append(section.start_s_m + fractions * (section.end_s_m - section.start_s_m))
        _, d = refine_stations(
            line, np.concatenate(xs), np.concatenate(ys), np.concatenate(guesses)
        )
        chain.offset_m = float(np.mean(d))
        chain.widths_m = [loaded.geometry(i).mean_width_m for i in chain.lanelet_ids]
        chain.speed_limits_mps = [loaded.geometry(i).speed_limit_mps for i in chain.lanelet_ids]


def _branches(
    loaded: LoadedMap,
    sections: list[Section],
    chains: list[Chain],
    chain_at: list[dict[int, int]],
) -> list[Branch]:
    """Successors that leave the corridor, classified (module docstring)."""
    branches: list[Branch] = []
    last = len(sections) - 1
    for chain in chains:
        for k, lanelet_id in enumerate(chain.lanelet_ids, start=chain.first_section):
            if k == last:
                continue  # past the corridor's end: not known to leave
            inside = set(sections[k + 1].lanelet_ids)
            for successor in loaded.successors(lanelet_id):
                if successor in inside:
                    continue
                branches.append(
                    _branch(loaded, sections, chain_at, chain, k, lanelet_id, successor)
                )
    return branches


def _branch(
    loaded: LoadedMap,
    sections: list[Section],
    chain_at: list[dict[int, int]],
    chain: Chain,
    k: int,
    from_id: int,
    to_id: int,
) -> Branch:
    kind = _branch_kind(loaded, from_id, to_id)
    fork = sections[k].end_s_m
    chain_start = sections[chain.first_section].start_s_m
    window = (max(fork - FORK_WINDOW_M, chain_start), fork)
    from_chain = chain.chain_id
    if kind == EXIT and k == chain.last_section and chain.first_section > 0:
        ids = sections[k].lanelet_ids
        pos = ids.index(from_id)
        if pos + 1 < len(ids):  # a deceleration lane beside a lane: its extent is the window
            chain.is_exit_lane = True
            from_chain = chain_at[k][ids[pos + 1]]
            window = (chain_start, fork)
    if kind == LEFT_TURN:
        window = (fork, fork)  # the stop line
    return Branch(chain.chain_id, k, fork, from_id, to_id, kind, from_chain, *window)


def _branch_kind(loaded: LoadedMap, from_id: int, to_id: int) -> str:
    """LEFT_TURN / RIGHT_TURN / STRAIGHT from ``turn_direction``; untagged: EXIT (to the
    right) or LEFT_BRANCH, by the side the successor goes against the current curvature."""
    turn = loaded.geometry(to_id).turn_direction
    if turn == TURN_LEFT:
        return LEFT_TURN
    if turn == TURN_RIGHT:
        return RIGHT_TURN
    if turn == STRAIGHT:
        return STRAIGHT
    here, there = loaded.geometry(from_id), loaded.geometry(to_id)
    probe = min(HEADING_PROBE_M, there.length_m)
    reach = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(there.centerline_m, axis=0).T))))
    k = int(np.clip(np.searchsorted(reach, probe), 0, len(reach) - 1))
    point = there.centerline_m[k] - here.centerline_m[-1]
    heading = here.end_heading_rad
    lateral = -math.sin(heading) * point[0] + math.cos(heading) * point[1]
    expected = 0.5 * here.end_curvature_per_m() * reach[k] ** 2
    return EXIT if lateral < expected else LEFT_BRANCH
