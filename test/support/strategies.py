"""Hypothesis strategies of planner inputs: any ego and agents, finite or not, on the shipped
roads."""

from __future__ import annotations

import math

from hypothesis import strategies as st

from cormcts_ros.planner import Agent, EgoState, Lane, Mission, Road, Scene
from cormcts_ros.worlds.scenario import SCENARIO_NAMES, load_scenario


def _roads() -> list[tuple[Road, Mission]]:
    shipped = [load_scenario(name).nominal() for name in SCENARIO_NAMES]
    single = Road((Lane(3.5, 13.9),))
    short = Road((Lane(3.5, 13.9, end_s_m=40.0), Lane(3.5, 13.9, start_s_m=20.0)))
    return [(inst.road, inst.mission) for inst in shipped] + [
        (single, Mission.drive_on()),
        (short, Mission.drive_on()),
    ]


ROADS = _roads()
ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)
ROAD_S = st.one_of(st.floats(-200.0, 400.0), ANY_FLOAT)
ROAD_D = st.one_of(
    st.floats(-10.0, 15.0), st.floats(-1e6, 1e6), ANY_FLOAT
)  # on, far off, or not a number
SPEED = st.one_of(st.floats(-30.0, 60.0), st.just(0.0), ANY_FLOAT)


@st.composite
def egos(draw) -> EgoState:
    return EgoState(
        draw(ROAD_S),
        draw(ROAD_D),
        draw(SPEED),
        draw(st.one_of(st.floats(-10.0, 10.0), ANY_FLOAT)),
        draw(st.one_of(st.floats(-1.0, 1.0), ANY_FLOAT)),
    )


@st.composite
def agents_near(draw, ego: EgoState, count: int) -> list[Agent]:
    """Agents anywhere, some exactly on (overlapping) the ego, with arbitrary sizes and speeds."""
    out = []
    for k in range(count):
        if draw(st.booleans()) and math.isfinite(ego.s_m) and math.isfinite(ego.d_m):
            s, d = (
                ego.s_m + draw(st.floats(-3.0, 3.0)),
                ego.d_m + draw(st.floats(-1.0, 1.0)),
            )  # overlapping
        else:
            s, d = draw(ROAD_S), draw(ROAD_D)
        size = st.one_of(st.floats(0.0, 20.0), ANY_FLOAT)
        out.append(Agent(draw(st.integers(-5, 10_000)), s, d, draw(SPEED), draw(size), draw(size)))
    return out


@st.composite
def scenes(draw, max_agents: int = 12) -> Scene:
    road, mission = draw(st.sampled_from(ROADS))
    ego = draw(egos())
    agents = draw(agents_near(ego, draw(st.integers(0, max_agents))))
    return Scene.build(ego, agents, road, mission)
