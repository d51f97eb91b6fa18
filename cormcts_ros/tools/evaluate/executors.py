"""Who runs the episodes: this process, a pool of local processes, or Ray.

Every executor keeps long-lived workers: a worker warms the planner's backend up once
(numba's compiled search, or its cache) and keeps its imports and caches (scenario files,
SUMO networks, libsumo) for all the episodes it runs. Results come back as they finish;
the caller orders them.

- ``local``: ``jobs == 1`` in this process, else a ``ProcessPoolExecutor`` of ``jobs``
  processes (started the way the world needs: SUMO's libsumo is never forked).
- ``ray``: one actor per job on a Ray cluster; a local one on loopback by default
  (started and stopped here, no dashboard, no usage reporting), or the cluster at
  ``address`` (``ray start --head`` on the head node, ``ray start --address=HEAD:6379``
  on the others; see docs/evaluation.md).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
from typing import Any, Callable, Iterator, Sequence

from cormcts_ros.tools.evaluate.tasks import EpisodeTask

EXECUTORS: tuple[str, ...] = ("local", "ray")
Result = tuple[dict[str, Any], "dict[str, Any] | None"]


def world_module(name: str):
    """The evaluation adapter of world ``name`` (``sim``, ``sumo`` or ``commonroad``)."""
    if name == "sim":
        from cormcts_ros.tools.evaluate import world_sim

        return world_sim
    if name == "sumo":
        from cormcts_ros.tools.evaluate import world_sumo

        return world_sumo
    if name == "commonroad":
        from cormcts_ros.tools.evaluate import world_commonroad

        return world_commonroad
    raise ValueError(f"unknown world {name!r}")


def warm_worker(backend: str) -> None:
    """Compile (or load) the planner backend once per worker process."""
    from cormcts_ros.planner import warm_up

    warm_up(backend)


def run_task(task: EpisodeTask) -> Result:
    """Run one episode in this process."""
    return world_module(task.world).run(task)


def run_local(tasks: Sequence[EpisodeTask], jobs: int, backend: str) -> Iterator[Result]:
    """Episodes in this process (``jobs == 1``) or in ``jobs`` worker processes."""
    if not tasks:
        return
    if jobs <= 1:
        warm_worker(backend)
        for task in tasks:
            yield run_task(task)
        return
    context = multiprocessing.get_context(world_module(tasks[0].world).PROCESS_START)
    with concurrent.futures.ProcessPoolExecutor(
        max_workers=jobs, mp_context=context, initializer=warm_worker, initargs=(backend,)
    ) as pool:
        futures = [pool.submit(run_task, task) for task in tasks]
        for future in concurrent.futures.as_completed(futures):
            yield future.result()


LOCAL_RAY_NODE_IP = "127.0.0.1"  # a local cluster stays on loopback


def run_ray(
    tasks: Sequence[EpisodeTask], jobs: int, backend: str, address: str | None
) -> Iterator[Result]:
    """Episodes on Ray actors (one per job), each keeping its planner and world warm."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # no usage reports leave the machine
    import ray
    from ray.util import ActorPool

    started_here = not ray.is_initialized()
    if started_here:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(
                num_cpus=jobs,
                include_dashboard=False,
                log_to_driver=False,
                _node_ip_address=LOCAL_RAY_NODE_IP,
            )
    try:
        worker = ray.remote(num_cpus=1)(EpisodeWorker)
        actors = [worker.remote(backend) for _ in range(max(1, jobs))]
        pool = ActorPool(actors)
        yield from pool.map_unordered(lambda actor, task: actor.run.remote(task), list(tasks))
    finally:
        if started_here:
            ray.shutdown()


class EpisodeWorker:
    """A long-lived Ray actor: the planner backend warmed up once, then episode after episode."""

    def __init__(self, backend: str) -> None:
        warm_worker(backend)

    def run(self, task: EpisodeTask) -> Result:
        return run_task(task)


def run_tasks(
    tasks: Sequence[EpisodeTask],
    executor: str,
    jobs: int,
    backend: str,
    address: str | None = None,
    on_done: Callable[[], None] | None = None,
) -> list[Result]:
    """Run every task on ``executor``; ``on_done`` is called after each episode (progress)."""
    results = []
    stream = (
        run_ray(tasks, jobs, backend, address)
        if executor == "ray"
        else run_local(tasks, jobs, backend)
    )
    for result in stream:
        results.append(result)
        if on_done is not None:
            on_done()
    return results
