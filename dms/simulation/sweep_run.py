"""One run of a sweep, and the executors that run many: in this process, a local process pool, Ray.

:func:`run_one` is the whole of a run: the resolved ``[dms]``/``[sim]`` tables built by the robot
config's parser (:func:`dms.simulation.sweep_tables.section_config`, then
:func:`dms.simulation.experiment.config_params` as ``mini sim paper`` does), one
:class:`~dms.simulation.sim.Simulation` (the one tick driver, :mod:`dms.runtime`), and a row of
results. The row depends only on the run's tables, seed and perception, never on where it ran:
the local pool, Ray and an Optuna study give the same rows
(the timing columns :data:`TIMING_COLUMNS` aside).

Every executor yields rows as runs finish (any order); the caller records each one at once
(:mod:`dms.simulation.sweep_store`), so an interrupted sweep keeps every finished run.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import socket
import time
from collections.abc import Iterable, Iterator
from typing import Any, Protocol

from dms.simulation.sim import PAPER_POLICY
from dms.simulation.sweep_spec import Run

CELLS = tuple(f"{m}.{p}" for m, row in PAPER_POLICY.items() for p in row)
"""Figure 8's ten cells, ``motivation.position``."""
TIMING_COLUMNS = ("wall_s", "cpu_s", "worker")
"""Columns that say how and where a run ran, not what it gave."""


def run_one(run: Run) -> dict[str, Any]:
    """Run the experiment of ``run`` and return its results (``key`` first, then the metrics)."""
    from dms.simulation.sim import Simulation, matches_paper_policy
    from dms.simulation.sweep_tables import resolved_params

    wall0, cpu0 = time.perf_counter(), time.process_time()
    params, sim = resolved_params(run.tables, f"sweep run {run.key}")
    simulation = Simulation(params, sim, seed=run.seed, profile=run.profile, perception=run.perception)
    try:
        result = simulation.run()
    finally:
        simulation.close()
    policy = result.policy
    ex_m, ex_s = result.exploration
    ix_m, ix_s = result.exploitation
    row: dict[str, Any] = {
        "key": run.key,
        "fig8": bool(matches_paper_policy(policy)),
        "fig8_cells": sum(policy.get(m, {}).get(p) == a for m, r in PAPER_POLICY.items() for p, a in r.items()),
        "exploration_mean": ex_m,
        "exploration_std": ex_s,
        "exploitation_mean": ix_m,
        "exploitation_std": ix_s,
        "decisions": result.decisions,
        # how fast it settled: the simulation's own PolicyConvergence (summary.json's "learning")
        "decisions_to_final": result.learning["decisions_to_final_policy"],
        "planning_updates": result.learning["planning_updates"],
        "device_faults": result.faults,
    }
    for cell in CELLS:
        m, p = cell.split(".")
        row[f"cell.{cell}"] = policy.get(m, {}).get(p, "")
    row["wall_s"] = time.perf_counter() - wall0
    row["cpu_s"] = time.process_time() - cpu0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


class Executor(Protocol):
    """Runs runs; yields each one's row when it finishes."""

    name: str
    workers: int

    def rows(self, runs: Iterable[Run]) -> Iterator[dict[str, Any]]: ...

    def close(self) -> None: ...


class InProcess:
    """``--jobs 1``: one run after the other in this process."""

    name = "in-process"
    workers = 1

    def rows(self, runs: Iterable[Run]) -> Iterator[dict[str, Any]]:
        for run in runs:
            yield run_one(run)

    def close(self) -> None:
        pass


def _quiet_worker() -> None:
    """A pool worker leaves Ctrl-C to the sweep, which stops handing out runs and records what finished."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalPool:
    """The default: a pool of ``workers`` processes on this machine (spawned: no fork of a process
    that has threads), at most ``2 * workers`` runs handed out at a time."""

    name = "local pool"

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool = cf.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                            initializer=_quiet_worker)  # fmt: skip

    def rows(self, runs: Iterable[Run]) -> Iterator[dict[str, Any]]:
        todo = iter(runs)
        pending: set[cf.Future[dict[str, Any]]] = set()
        window = 2 * self.workers
        while True:
            for run in todo:
                pending.add(self._pool.submit(run_one, run))
                if len(pending) >= window:
                    break
            if not pending:
                return
            done, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for future in done:
                yield future.result()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class RayCluster:
    """``--ray ADDRESS|auto|local``: the same runs as Ray tasks, one task per run.

    ``local`` starts a Ray instance on this machine with ``workers`` CPUs (and stops it after);
    ``auto`` or an address joins a running cluster, whose nodes must have this package installed
    (``pip install "mini-hw[sweep,ray]"``). A process that already called ``ray.init`` is reused."""

    name = "ray"

    def __init__(self, address: str, workers: int) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ValueError(f"--ray needs Ray ({exc}); install the extra: pip install 'mini-hw[ray]'") from None
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            try:
                if address == "local":
                    # Ray's servers listen on every interface: they let in only holders of the
                    # cluster's token (Ray's token authentication, kept in ~/.ray/auth_token).
                    os.environ.setdefault("RAY_AUTH_MODE", "token")
                    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                             configure_logging=False)  # fmt: skip
                else:
                    ray.init(address=address, log_to_driver=False)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise ValueError(f"--ray {address}: cannot reach a Ray cluster: {str(exc).splitlines()[0]}") from None
            self._started = True
        self.workers = max(1, int(ray.cluster_resources().get("CPU", workers)))
        self._task = ray.remote(num_cpus=1, max_retries=2)(run_one)

    def rows(self, runs: Iterable[Run]) -> Iterator[dict[str, Any]]:
        ray = self._ray
        todo = iter(runs)
        pending: list[Any] = []
        window = 4 * self.workers
        while True:
            for run in todo:
                pending.append(self._task.remote(run))
                if len(pending) >= window:
                    break
            if not pending:
                return
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()


def make_executor(jobs: int, ray_address: str | None) -> Executor:
    if ray_address is not None:
        return RayCluster(ray_address, jobs)
    return InProcess() if jobs == 1 else LocalPool(jobs)
