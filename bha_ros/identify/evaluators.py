"""Where the model runs of a fit are evaluated: in this process, in local worker
processes (`--workers N`), or on a Dask distributed cluster (`--dask ADDRESS`).

All three map `simulate.run_task` over a list of Tasks and return the Predictions in order;
results do not depend on which one runs them (each Task is self-contained).
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

from bha_ros.errors import BhaError
from bha_ros.identify.simulate import Prediction, Task, run_task


class SerialEvaluator:
    """Runs every task here, one after the other."""

    description = "this process"

    def map(self, tasks: Sequence[Task]) -> list[Prediction]:
        return [run_task(t) for t in tasks]

    def close(self) -> None:
        pass


class ProcessEvaluator:
    """A pool of `workers` local processes."""

    def __init__(self, workers: int) -> None:
        self.description = f"{workers} local processes"
        self._pool = ProcessPoolExecutor(max_workers=workers)

    def map(self, tasks: Sequence[Task]) -> list[Prediction]:
        return list(self._pool.map(run_task, tasks))

    def close(self) -> None:
        self._pool.shutdown(cancel_futures=True)


class DaskEvaluator:
    """The workers of a running dask.distributed scheduler at `address` (or a Client)."""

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
        # pure=False: equal tasks are still run (they are cheap to key, and must not be merged
        # with a stale result from an earlier fit).
        futures = self._client.map(run_task, list(tasks), pure=False)
        return self._client.gather(futures)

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
