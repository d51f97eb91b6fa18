"""Plots of the closed-loop evaluation (matplotlib, Agg backend: no display needed).

- ``path_<scenario>.png`` (paper Fig. 5c/d): top, the ego's path on the road (s, d) for each
  planner on the nominal scenario, dots every second coloured by elapsed time, the lead
  vehicle's positions in purple, lane ends / exit window / stop line drawn; bottom, the
  ego's and the lead's station over time.
- ``plan_time_violin.png`` (paper Fig. 5e): the distribution of planning time per planner
  over every episode of the run, medians annotated.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from cormcts_ros.planner.road import Road  # noqa: E402
from cormcts_ros.tools.evaluate.report import pooled_plan_times_ms  # noqa: E402
from cormcts_ros.worlds.scenario import Scenario  # noqa: E402

PLANNER_COLORS = {
    "cor_mp": "tab:green",
    "cor_mcts": "black",
    "cor_mcts_no_pruning": "tab:orange",
    "idm_mobil": "tab:blue",
}
LEAD_COLOR = "purple"
MARK_EVERY_S = 1.0  # [s] spacing of the time-coloured dots on the paths
FIG_DPI = 110


def _color(planner: str, index: int) -> str:
    return PLANNER_COLORS.get(planner, f"C{index % 10}")


def _draw_road(ax: plt.Axes, road: Road, s_min: float, s_max: float) -> None:
    """Lanes as grey bands (ending where the lane ends), the exit window, the stop line."""
    for i, lane in enumerate(road.lanes):
        c, half = road.lane_center_d_m(i), 0.5 * lane.width_m
        start, end = max(lane.start_s_m, s_min), min(lane.end_s_m, s_max)
        ax.fill_between([start, end], c - half, c + half, color="0.93", zorder=0)
        ax.plot([start, end], [c + half, c + half], color="0.6", lw=0.8, zorder=1)
        ax.plot([start, end], [c - half, c - half], color="0.6", lw=0.8, zorder=1)
        if math.isfinite(lane.end_s_m) and lane.end_s_m < s_max:
            ax.plot(
                [lane.end_s_m, lane.end_s_m], [c - half, c + half], color="red", lw=2.5, zorder=2
            )
            ax.annotate(
                "lane end",
                (lane.end_s_m, c + half),
                fontsize=7,
                color="red",
                ha="right",
                va="bottom",
            )
    for ramp in road.exits:
        c, half = road.lane_center_d_m(ramp.from_lane), 0.5 * road.lanes[ramp.from_lane].width_m
        ax.fill_between(
            [ramp.diverge_start_s_m, ramp.diverge_end_s_m],
            c - half - 2.0,
            c - half,
            color="tab:green",
            alpha=0.25,
            zorder=0,
        )
        ax.annotate(
            f"exit window ({ramp.name})",
            (ramp.diverge_start_s_m, c - half - 2.0),
            fontsize=7,
            color="tab:green",
            va="bottom",
        )
    if road.intersection is not None:
        stop = road.intersection.stop_line_s_m
        ax.axvline(stop, color="tab:red", ls="--", lw=1.2, zorder=2)
        ax.annotate(
            "stop line",
            (stop, ax.get_ylim()[1] if ax.get_ylim() else 0.0),
            fontsize=7,
            color="tab:red",
        )


def _marks(time_s: np.ndarray) -> np.ndarray:
    """Indices of the samples closest to whole multiples of MARK_EVERY_S."""
    if time_s.size == 0:
        return np.zeros(0, dtype=int)
    targets = np.arange(0.0, time_s[-1] + 1e-9, MARK_EVERY_S)
    return np.unique(np.searchsorted(time_s, targets - 1e-9).clip(0, time_s.size - 1))


def _s_range(road: Road, traces: Any) -> tuple[float, float]:
    """Stations shown: the egos' paths and the road features they met (the lead is clipped)."""
    s_values = [x for t in traces for x in t["trace"]["s_m"]]
    features = [lane.end_s_m for lane in road.lanes if math.isfinite(lane.end_s_m)]
    features += [ramp.diverge_end_s_m for ramp in road.exits]
    if road.intersection is not None:
        features.append(road.intersection.stop_line_s_m)
    s_min = min(s_values, default=0.0) - 5.0
    return s_min, max(s_values + features, default=100.0) + 20.0


def plot_paths(
    path: Path, scenario: Scenario, traces: Sequence[dict[str, Any]], planners: Sequence[str]
) -> None:
    """The nominal paths of every planner on one scenario (paper Fig. 5c/d)."""
    road = scenario.nominal().road
    fig, (top, bottom) = plt.subplots(
        2, 1, figsize=(11, 8), gridspec_kw={"height_ratios": [1.2, 1.0]}
    )
    by_planner = {t["planner"]: t for t in traces if t["scenario"] == scenario.name}
    s_min, s_max = _s_range(road, by_planner.values())
    top.set_ylim(
        -0.5 * road.lanes[0].width_m - 2.5, road.lane_center_d_m(road.lane_count - 1) + 3.0
    )
    _draw_road(top, road, s_min, s_max)
    scatter = None
    t_max = max((t["trace"]["time_s"][-1] for t in by_planner.values()), default=1.0)
    for index, planner in enumerate(planners):
        trace = by_planner.get(planner)
        if trace is None:
            continue
        tr = trace["trace"]
        t = np.asarray(tr["time_s"], dtype=float)
        s, d = np.asarray(tr["s_m"], dtype=float), np.asarray(tr["d_m"], dtype=float)
        color = _color(planner, index)
        label = f"{planner}: {trace['outcome']}"
        top.plot(s, d, color=color, lw=2.0, label=label, zorder=3)
        marks = _marks(t)
        scatter = top.scatter(
            s[marks],
            d[marks],
            c=t[marks],
            cmap="viridis",
            vmin=0.0,
            vmax=t_max,
            s=14,
            zorder=4,
            edgecolors=color,
            linewidths=0.6,
        )
        lead_s = np.array([np.nan if v is None else v for v in tr["lead_s_m"]], dtype=float)
        lead_d = np.array([np.nan if v is None else v for v in tr["lead_d_m"]], dtype=float)
        top.scatter(
            lead_s[marks],
            lead_d[marks],
            color=LEAD_COLOR,
            s=10,
            marker="s",
            alpha=0.5,
            zorder=3,
            label="lead vehicle" if index == 0 else None,
        )
        bottom.plot(t, s, color=color, lw=2.0, label=label)
        bottom.plot(
            t,
            lead_s,
            color=LEAD_COLOR,
            lw=1.0,
            ls="--",
            alpha=0.7,
            label="lead vehicle" if index == 0 else None,
        )
    top.set_xlim(s_min, s_max)
    top.set_xlabel("s along the road [m]")
    top.set_ylabel("d lateral [m] (+left)")
    top.set_title(
        f"{scenario.name} (nominal): ego path per planner; dots every {MARK_EVERY_S:g} s "
        f"coloured by time; purple = lead vehicle"
    )
    top.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=5, frameon=False)
    if scatter is not None:
        fig.colorbar(scatter, ax=top, label="time [s]", pad=0.01)
    bottom.set_xlabel("time [s]")
    bottom.set_ylabel("s [m]")
    bottom.grid(alpha=0.3)
    bottom.legend(fontsize=7, loc="upper left", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=FIG_DPI)
    plt.close(fig)


def plot_plan_time_violins(
    path: Path, records: Sequence[dict[str, Any]], planners: Sequence[str]
) -> None:
    """Distribution of planning time per planner (paper Fig. 5e), log scale."""
    pooled = pooled_plan_times_ms(records, planners)
    names = [p for p in planners if pooled[p].size]
    data = [np.maximum(pooled[p], 1e-3) for p in names]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    if data:
        parts = ax.violinplot(data, showmedians=True, showextrema=True)
        for body, name in zip(parts["bodies"], names):
            body.set_facecolor(_color(name, names.index(name)))
            body.set_alpha(0.5)
        for k, name in enumerate(names, start=1):
            median = float(np.median(pooled[name]))
            ax.annotate(
                f"median {median:.2f} ms\n(n={pooled[name].size})",
                (k, median),
                xytext=(8, 0),
                textcoords="offset points",
                fontsize=8,
                va="center",
            )
    ax.set_xticks(range(1, len(names) + 1), names)
    ax.set_yscale("log")
    ax.set_ylabel("planning time per call [ms] (log)")
    ax.set_title("Planning time per planner over all episodes (cf. paper Fig. 5e)")
    ax.grid(axis="y", alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=FIG_DPI)
    plt.close(fig)


def render_all(
    plot_dir: Path,
    records: Sequence[dict[str, Any]],
    traces: Sequence[dict[str, Any]],
    scenarios: Sequence[Scenario],
    planners: Sequence[str],
) -> list[str]:
    """Render every plot; returns the file names (relative to ``plot_dir``)."""
    plot_dir.mkdir(parents=True, exist_ok=True)
    names = []
    for scenario in scenarios:
        name = f"path_{scenario.name}.png"
        plot_paths(plot_dir / name, scenario, traces, planners)
        names.append(name)
    plot_plan_time_violins(plot_dir / "plan_time_violin.png", records, planners)
    names.append("plan_time_violin.png")
    return names
