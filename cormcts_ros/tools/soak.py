"""In-process soak benchmark of the planner: ``cormcts soak --cycles N [--json]``.

Runs ``N`` planning cycles (default 100,000) of COR-MCTS at the paper's budget (50 nodes,
1 s deadline: the vehicle profile's 100 ms budget would make 100k cycles far too long)
on randomised scenes (:func:`cormcts_ros.tools.bench.random_scenes`, regenerated in chunks with
a varying number of vehicles so the scene pool itself does not grow), optionally through
the tactical supervisor (the node's decision pipeline), and prints:

- crashes: cycles in which ``plan`` (or the supervisor) raised, with the first messages;
- memory: resident set size after the warm-up and at the end (``/proc/self/statm``,
  falling back to ``resource.getrusage`` peak RSS), growth in %, samples over the run;
- deadline: overrun = elapsed - deadline per plan; a plan overruns when it exceeds the
  deadline by more than one expansion (its own mean time per node), and the count of
  such plans; plus plan-time percentiles.

Garbage collection follows the node's policy (:mod:`cormcts_ros.ros.gc_policy`: startup
objects frozen, automatic collection off, a collection after every cycle); ``--gc auto``
keeps Python's automatic collection for comparison.

Targets: no crash, memory growth under 5 % and under 10 MiB, no overrun beyond one
expansion.
The exit code is 1 when a target is missed. Not part of the default test run.
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import os
import resource
import sys
import time
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from cormcts_ros.planner import PlannerConfig, SupervisorConfig, make_planner
from cormcts_ros.planner.backends import warm_up
from cormcts_ros.ros.gc_policy import adopt_cycle_gc_policy, collect_between_cycles
from cormcts_ros.tools.bench import random_scenes

DEFAULT_CYCLES = 100_000
NODE_BUDGET = 50  # [-] the paper's node budget
DEADLINE_S = 1.0  # [s] the paper's deadline
CHUNK_SCENES = 200  # scenes generated at a time (the pool is replaced, not grown)
# [-] vehicles per scene, drawn from 0..MAX_VEHICLES per chunk; more do not fit the bench
# generator's 20 m spacing on the shorter roads and make scene generation dominate the run
MAX_VEHICLES = 16
# the first cycles (imports, caches, allocator pools) are excluded from the baseline
WARMUP_FRACTION = 0.05
MIN_WARMUP_CYCLES = 50
MEMORY_SAMPLES = 10  # RSS samples over the run
MEMORY_GROWTH_LIMIT = 0.05  # [-] target: growth under 5 %
MEMORY_GROWTH_LIMIT_MIB = 10.0  # [MiB] target: growth under 10 MiB after the warm-up
MAX_CRASH_MESSAGES = 5
SUPERVISOR_PERIOD_S = 0.2  # [s] time between cycles as the supervisor sees it


def rss_bytes() -> int:
    """Current resident set size [bytes]; peak RSS where /proc is not available."""
    try:
        with open("/proc/self/statm", encoding="ascii") as stream:
            return int(stream.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB


@dataclass
class SoakResult:
    """The figures of one soak run (JSON-ready via ``as_dict``)."""

    cycles: int
    seed: int
    supervisor: bool
    gc_policy: str = "cycle"  # "cycle": the node's policy; "auto": Python's automatic collection
    crashes: int = 0
    crash_messages: list[str] = field(default_factory=list)
    warmup_cycles: int = 0
    rss_start_mib: float = 0.0
    rss_end_mib: float = 0.0
    rss_growth_pct: float = 0.0
    # from the middle sample to the end: a leak keeps growing here
    rss_growth_second_half_pct: float = 0.0
    rss_peak_mib: float = 0.0
    rss_samples_mib: list[float] = field(default_factory=list)
    deadline_s: float = DEADLINE_S
    node_budget: int = NODE_BUDGET
    overruns: int = 0  # plans beyond deadline + one expansion
    max_overrun_s: float = -float("inf")  # max(elapsed - deadline)
    max_overrun_over_expansion: float = -float("inf")  # max((elapsed - deadline) / expansion time)
    plan_median_ms: float = 0.0
    plan_p99_ms: float = 0.0
    plan_max_ms: float = 0.0
    stop_reasons: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0

    @property
    def passed(self) -> bool:
        return (
            self.crashes == 0
            and self.overruns == 0
            and self.rss_growth_pct < 100.0 * MEMORY_GROWTH_LIMIT
            and self.rss_end_mib - self.rss_start_mib < MEMORY_GROWTH_LIMIT_MIB
        )

    def as_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out["passed"] = self.passed
        return out


def _scene_chunks(seed: int):
    """Endless chunks of random scenes, each with its own vehicle count and seed."""
    rng = np.random.default_rng(seed)
    while True:
        vehicles = int(rng.integers(0, MAX_VEHICLES + 1))
        yield random_scenes(CHUNK_SCENES, vehicles, int(rng.integers(0, 2**31 - 1)))


def run_soak(
    cycles: int, seed: int = 0, supervisor: bool = False, gc_policy: str = "cycle"
) -> SoakResult:
    """Plan ``cycles`` times; count crashes, track RSS and deadline overruns."""
    config = PlannerConfig()
    config = dataclasses.replace(
        config,
        search=dataclasses.replace(
            config.search, node_budget=NODE_BUDGET, time_budget_s=DEADLINE_S
        ),
    )
    warm_up(config.search.backend)  # compile before the clock starts
    planner = make_planner(
        "cor_mcts", config, supervisor=SupervisorConfig() if supervisor else None
    )
    result = SoakResult(cycles, seed, supervisor, gc_policy)
    if gc_policy == "cycle":
        adopt_cycle_gc_policy()
    result.warmup_cycles = min(cycles, max(MIN_WARMUP_CYCLES, int(WARMUP_FRACTION * cycles)))
    sample_every = max(1, cycles // MEMORY_SAMPLES)
    plan_ms = np.empty(cycles)
    chunks = _scene_chunks(seed)
    scenes: list = []
    started = time.perf_counter()
    rss_start = rss_bytes()
    for k in range(cycles):
        if not scenes:
            scenes = list(reversed(next(chunks)))
        scene = scenes.pop()
        try:
            decision = planner.plan(scene, now_s=k * SUPERVISOR_PERIOD_S)
        except Exception as exc:  # noqa: BLE001 - counting crashes is the point of the soak
            result.crashes += 1
            if len(result.crash_messages) < MAX_CRASH_MESSAGES:
                result.crash_messages.append(f"cycle {k}: {type(exc).__name__}: {exc}")
            plan_ms[k] = np.nan
            continue
        _account(result, decision, plan_ms, k)
        collect_between_cycles()
        if k + 1 == result.warmup_cycles:
            rss_start = rss_bytes()
        if (k + 1) % sample_every == 0:
            result.rss_samples_mib.append(round(rss_bytes() / 2**20, 2))
    result.wall_s = time.perf_counter() - started
    gc.enable()
    rss_end = rss_bytes()
    result.rss_start_mib = rss_start / 2**20
    result.rss_end_mib = rss_end / 2**20
    result.rss_growth_pct = 100.0 * (rss_end - rss_start) / rss_start
    if len(result.rss_samples_mib) >= 2:
        middle = result.rss_samples_mib[len(result.rss_samples_mib) // 2 - 1]
        result.rss_growth_second_half_pct = 100.0 * (result.rss_end_mib - middle) / middle
    result.rss_peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    done = plan_ms[np.isfinite(plan_ms)]
    if done.size:
        result.plan_median_ms = float(np.median(done))
        result.plan_p99_ms = float(np.percentile(done, 99))
        result.plan_max_ms = float(done.max())
    return result


def _account(result: SoakResult, decision, plan_ms: np.ndarray, k: int) -> None:
    """Record one plan's time, stop reason and deadline overrun."""
    elapsed = decision.elapsed_s
    plan_ms[k] = 1e3 * elapsed
    result.stop_reasons[decision.stop_reason] = (
        result.stop_reasons.get(decision.stop_reason, 0) + 1
    )
    expansion_s = elapsed / max(1, decision.nodes - 1)  # this plan's mean time per expansion
    overrun = elapsed - result.deadline_s
    result.max_overrun_s = max(result.max_overrun_s, overrun)
    result.max_overrun_over_expansion = max(
        result.max_overrun_over_expansion, overrun / expansion_s
    )
    if overrun > expansion_s:
        result.overruns += 1


def format_report(r: SoakResult) -> str:
    verdict = "PASS" if r.passed else "FAIL"
    lines = [
        f"COR-MCTS soak: {r.cycles} cycles, {r.node_budget} nodes / {r.deadline_s:g} s deadline, "
        f"seed {r.seed}"
        f"{', with supervisor' if r.supervisor else ''}: {verdict}",
        f"wall time:        {r.wall_s:.1f} s ({1e3 * r.wall_s / max(1, r.cycles):.2f} ms per "
        f"cycle)",
        f"crashes:          {r.crashes}" + "".join(f"\n  {m}" for m in r.crash_messages),
        f"RSS:              {r.rss_start_mib:.1f} MiB after {r.warmup_cycles} warm-up cycles -> "
        f"{r.rss_end_mib:.1f} MiB at the end ({r.rss_end_mib - r.rss_start_mib:+.1f} MiB, "
        f"{r.rss_growth_pct:+.2f} %, targets < {MEMORY_GROWTH_LIMIT_MIB:g} MiB and < "
        f"{100 * MEMORY_GROWTH_LIMIT:.0f} %; gc {r.gc_policy}); second half "
        f"{r.rss_growth_second_half_pct:+.2f} %; "
        f"peak (getrusage) {r.rss_peak_mib:.1f} MiB",
        f"RSS samples:      {', '.join(f'{x:.1f}' for x in r.rss_samples_mib)} MiB",
        f"deadline:         max elapsed - deadline = {r.max_overrun_s * 1e3:.1f} ms "
        f"({r.max_overrun_over_expansion:.1f} expansions); overruns beyond one expansion: "
        f"{r.overruns}",
        f"plan time:        median {r.plan_median_ms:.2f} ms, p99 {r.plan_p99_ms:.2f} ms, max "
        f"{r.plan_max_ms:.2f} ms",
        f"stop reasons:     {', '.join(f'{k} {v}' for k, v in sorted(r.stop_reasons.items()))}",
    ]
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m cormcts_ros.tools.soak", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("--cycles", type=int, default=DEFAULT_CYCLES, help="planning cycles")
    parser.add_argument("--seed", type=int, default=0, help="seed of the scene generator")
    parser.add_argument(
        "--supervisor",
        action="store_true",
        help="plan through the tactical supervisor (the node's decision pipeline)",
    )
    parser.add_argument(
        "--gc",
        choices=("cycle", "auto"),
        default="cycle",
        help="garbage collection: the node's policy (default) or Python's automatic one",
    )
    parser.add_argument(
        "--json", action="store_true", help="print one JSON object instead of the report"
    )
    args = parser.parse_args(argv)
    if args.cycles < 1:
        print("error: --cycles must be >= 1", file=sys.stderr)
        return 2
    result = run_soak(args.cycles, args.seed, args.supervisor, args.gc)
    print(
        json.dumps(result.as_dict(), indent=2, sort_keys=True)
        if args.json
        else format_report(result)
    )
    return 0 if result.passed else 1


if __name__ == "__main__":
    sys.exit(main())
