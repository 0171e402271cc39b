"""Where a study's tasks run: in this process, this machine's processes, or
a Dask cluster (dask.distributed).

Every task is a pure function of its own description (seeds included), and
results come back in the tasks' order, so a study's figures do not depend on
where, or on how many workers, it ran.
"""

from __future__ import annotations

import functools
import multiprocessing
import os
from collections.abc import Callable, Sequence
from typing import Any

from igrip_drake.app.scenario import ScenarioError

Progress = Callable[[int, int], None]


def _Indexed(function: Callable, item: tuple[int, Any]) -> tuple[int, Any]:
    index, task = item
    return index, function(task)


def MapTasks(
    function: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    jobs: int | None = None,
    scheduler: Any = None,
    progress: Progress | None = None,
) -> tuple[list[Any], int]:
    """function(task) for every task, in the tasks' order.

    Args:
      function: a module-level function (it is pickled to the workers).
      tasks: picklable task descriptions.
      jobs: local processes (default: the cores; 1 runs in this process).
        Ignored with a scheduler.
      scheduler: a Dask scheduler's address ("tcp://host:8786") or a
        distributed.Client; None runs locally.
      progress: called with (done, total) after each task.

    Returns:
      (results, the number of workers that ran them).
    """
    if scheduler is not None:
        return _MapDask(function, tasks, scheduler, progress)
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(tasks)))
    results: list[Any] = [None] * len(tasks)
    if jobs == 1:
        for i, task in enumerate(tasks):
            results[i] = function(task)
            if progress:
                progress(i + 1, len(tasks))
        return results, 1
    context = multiprocessing.get_context("spawn")
    with context.Pool(jobs) as pool:
        work = functools.partial(_Indexed, function)
        for done, (i, r) in enumerate(
            pool.imap_unordered(work, list(enumerate(tasks))), start=1
        ):
            results[i] = r
            if progress:
                progress(done, len(tasks))
    return results, jobs


def _MapDask(function, tasks, scheduler, progress) -> tuple[list[Any], int]:
    from distributed import Client, as_completed

    if isinstance(scheduler, Client):
        client = scheduler
    else:
        try:
            client = Client(scheduler, timeout=10)
        except (OSError, TimeoutError, ValueError) as e:
            raise ScenarioError(
                f"--scheduler {scheduler}: cannot connect ({e})"
            ) from None
    try:
        workers = max(1, sum(client.nthreads().values()))
        futures = client.map(function, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(tasks)
        for done, future in enumerate(as_completed(futures), start=1):
            results[index[future.key]] = future.result()
            if progress:
                progress(done, len(tasks))
        return results, workers
    finally:
        if client is not scheduler:
            client.close()
