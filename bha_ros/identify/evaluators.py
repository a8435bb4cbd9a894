"""Where the model runs of a fit are evaluated: in this process, in local worker
processes (`--workers N`), or on a Dask distributed cluster (`--dask ADDRESS`).

All three split a list of Tasks into one batch per worker, run each batch with
`simulate.run_tasks` (one call per worker: the time responses of a batch go through the
model's batch API) and return the Predictions in the order of the tasks. Results do not
depend on which one runs them, nor on the split (each Task is self-contained).
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

from bha_ros.errors import BhaError
from bha_ros.identify.simulate import Prediction, Task, run_tasks


def split(tasks: Sequence[Task], parts: int) -> list[list[int]]:
    """Indices of `tasks` in at most `parts` non-empty batches, dealt in turn (tasks come
    grouped by parameter set, so each batch gets a share of every kind and length)."""
    count = max(1, min(parts, len(tasks)))
    return [list(range(k, len(tasks), count)) for k in range(count)] if tasks else []


def _gather(tasks: Sequence[Task], batches: list[list[int]], results) -> list[Prediction]:
    out: list[Prediction | None] = [None] * len(tasks)
    for indices, predictions in zip(batches, results):
        for i, prediction in zip(indices, predictions):
            out[i] = prediction
    return [p for p in out if p is not None]


class SerialEvaluator:
    """Runs every task here, as one batch."""

    description = "this process"

    def map(self, tasks: Sequence[Task]) -> list[Prediction]:
        return run_tasks(tasks)

    def close(self) -> None:
        pass


class ProcessEvaluator:
    """A pool of `workers` local processes, one batch each."""

    def __init__(self, workers: int) -> None:
        self.description = f"{workers} local processes"
        self._workers = workers
        self._pool = ProcessPoolExecutor(max_workers=workers)

    def map(self, tasks: Sequence[Task]) -> list[Prediction]:
        batches = split(tasks, self._workers)
        return _gather(tasks, batches, self._pool.map(run_tasks, [[tasks[i] for i in b] for b in batches]))

    def close(self) -> None:
        self._pool.shutdown(cancel_futures=True)


class DaskEvaluator:
    """The workers of a running dask.distributed scheduler at `address` (or a Client), one
    batch per worker thread."""

    def __init__(self, address) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise BhaError("--dask needs the optional dependency dask.distributed: "
                           "pip install 'bha_ros[dask]' (or the pinned requirements.txt)") from None
        if isinstance(address, Client):
            self._client, self._own = address, False
        else:
            try:
                self._client, self._own = Client(address, timeout="10s"), True
            except (OSError, TimeoutError, ValueError) as exc:
                raise BhaError(f"--dask {address}: cannot reach a Dask scheduler there ({exc})") from None
        self.description = f"Dask cluster at {self._client.scheduler.address}"

    def map(self, tasks: Sequence[Task]) -> list[Prediction]:
        batches = split(tasks, sum(self._client.nthreads().values()))
        # pure=False: equal batches are still run (they must not be merged with a stale
        # result from an earlier fit).
        futures = self._client.map(run_tasks, [[tasks[i] for i in b] for b in batches], pure=False)
        return _gather(tasks, batches, self._client.gather(futures))

    def close(self) -> None:
        if self._own:
            self._client.close()


def make_evaluator(workers: int | None = None, dask_address: str | None = None):
    """The evaluator for the CLI's options: Dask if an address is given, else `workers`
    local processes (default: the CPU count; 1 runs everything in this process).

    Raises:
        BhaError: both options, or a worker count below 1.
    """
    if dask_address is not None:
        if workers is not None:
            raise BhaError("give --workers or --dask, not both (the Dask cluster has its own workers)")
        return DaskEvaluator(dask_address)
    count = (os.cpu_count() or 1) if workers is None else workers
    if count < 1:
        raise BhaError(f"--workers {workers} not allowed: must be >= 1")
    return SerialEvaluator() if count == 1 else ProcessEvaluator(count)
