"""Writes highway_ramps.nod.xml and highway_ramps.edg.xml (run in this directory).

The carriageway's median (its left border) is straight 150 m, a right arc of R = 600 m
for 400 m, straight 250 m, a left arc of R = 400 m for 500 m, straight 550 m; every edge
of the main road takes its piece of that line as its shape (netconvert puts the lanes to
the right of an edge's shape), so through lanes stay aligned across the added lanes.
Shapes have a point every 5 m; the ramps meet the carriageway tangentially.
highway_ramps.con.xml is written by hand. See README.md for the netconvert command.
"""

import math

STEP = 5.0  # [m] shape points along curves
# median (left border of the carriageway): pieces of (length [m], curvature [1/m], + = left)
PIECES = [(150.0, 0.0), (400.0, -1 / 600.0), (250.0, 0.0), (500.0, 1 / 400.0), (550.0, 0.0)]


def median(u):
    """(x, y, heading) of the median at arc length u."""
    x = y = h = 0.0
    for length, k in PIECES:
        step = min(u, length)
        if k == 0.0:
            x, y = x + step * math.cos(h), y + step * math.sin(h)
        else:
            r = 1.0 / k
            x, y = (
                x + r * (math.sin(h + k * step) - math.sin(h)),
                y - r * (math.cos(h + k * step) - math.cos(h)),
            )
        h += k * step
        u -= step
        if u <= 0.0:
            break
    if u > 0.0:
        x, y = x + u * math.cos(h), y + u * math.sin(h)
    return x, y, h


def at(u, off):
    """World point at arc length u, ``off`` to the left of the median (negative: right)."""
    x, y, h = median(u)
    return x - off * math.sin(h), y + off * math.cos(h)


def samples(u0, u1, off0=0.0, off1=None):
    off1 = off0 if off1 is None else off1
    n = max(1, math.ceil((u1 - u0) / STEP))
    return [at(u0 + (u1 - u0) * i / n, off0 + (off1 - off0) * i / n) for i in range(n + 1)]


def shape(points):
    return " ".join(f"{x:.2f},{y:.2f}" for x, y in points)


MAIN, AUX = 3.75, 3.5  # [m] lane widths: through lanes, ramps and added lanes
V_MAIN, V_RAMP = 22.22, 16.67  # [m/s] 80 and 60 km/h
U = {
    "start": 0.0,
    "merge": 400.0,
    "merge_end": 650.0,
    "diverge": 1250.0,
    "split": 1450.0,
    "end": 1850.0,
}
nodes = {name: at(u, -3.75) for name, u in U.items()}
nodes["ramp_in"] = at(150.0, -60.0)
nodes["ramp_out"] = at(1650.0, -70.0)


def ramp(u0, u1, off_join, off_far, joins_at_end):
    """A ramp that meets the carriageway tangentially: offset quadratic in u."""
    n = math.ceil((u1 - u0) / STEP)
    points = []
    for i in range(n + 1):
        t = i / n
        far = (1.0 - t) ** 2 if joins_at_end else t**2
        points.append(at(u0 + (u1 - u0) * t, off_join + (off_far - off_join) * far))
    return points


on_ramp = ramp(150.0, 400.0, -7.5, -60.0, True)
off_ramp = ramp(1450.0, 1650.0, -7.5, -70.0, False)
edges = [
    ("approach", "start", "merge", 2, V_MAIN, MAIN, samples(0.0, 400.0)),
    ("merge", "merge", "merge_end", 3, V_MAIN, MAIN, samples(400.0, 650.0)),
    ("mid", "merge_end", "diverge", 2, V_MAIN, MAIN, samples(650.0, 1250.0)),
    ("diverge", "diverge", "split", 3, V_MAIN, MAIN, samples(1250.0, 1450.0)),
    ("main_out", "split", "end", 2, V_MAIN, MAIN, samples(1450.0, 1850.0)),
    ("on_ramp", "ramp_in", "merge", 1, V_RAMP, AUX, on_ramp),
    ("off_ramp", "split", "ramp_out", 1, V_RAMP, AUX, off_ramp),
]
lane_overrides = {  # (edge, lane) -> (width, speed): the added lanes
    ("merge", 0): (AUX, V_MAIN),
    ("diverge", 0): (AUX, V_RAMP),
}
with open("highway_ramps.nod.xml", "w") as f:
    f.write("<nodes>\n")
    for name, (x, y) in nodes.items():
        kind = "dead_end" if name in ("start", "end", "ramp_in", "ramp_out") else "priority"
        f.write(f'    <node id="{name}" x="{x:.2f}" y="{y:.2f}" type="{kind}"/>\n')
    f.write("</nodes>\n")
with open("highway_ramps.edg.xml", "w") as f:
    f.write("<edges>\n")
    for eid, a, b, lanes, v, w, pts in edges:
        extra = [
            (i, *lane_overrides[(eid, i)]) for i in range(lanes) if (eid, i) in lane_overrides
        ]
        attrs = f'id="{eid}" from="{a}" to="{b}" numLanes="{lanes}" speed="{v}" width="{w}"'
        if not extra:
            f.write(f'    <edge {attrs}\n          shape="{shape(pts)}"/>\n')
            continue
        f.write(f'    <edge {attrs}\n          shape="{shape(pts)}">\n')
        for i, lw, lv in extra:
            f.write(f'        <lane index="{i}" width="{lw}" speed="{lv}"/>\n')
        f.write("    </edge>\n")
    f.write("</edges>\n")
