"""Run a campaign on Dask distributed: one task per flight, results to Parquet as they complete.

The default is an embedded ``LocalCluster`` (one single-threaded worker process
per core); ``scheduler="tcp://HOST:PORT"`` joins an existing cluster whose
workers run the same installation. The campaign spec (with its base Scenario
object) is scattered to the workers once; each task gets a :class:`Draw`.

A worker that dies costs only the flights it held: the nanny restarts it and the
scheduler re-runs its tasks (up to ``distributed.scheduler.allowed-failures``
times, then the row is recorded as ``lost`` and flown again on the next run).
Rows are flushed every ``batch_rows`` flights or ``batch_s`` seconds, so a
killed run keeps what it finished; a rerun resumes from the folder.
"""

from __future__ import annotations

import logging
import os
import time
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

from campaign.spec import CampaignSpec
from campaign.store import ResultStore
from campaign.task import failed_row, fly

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunStats:
    flights: int  # in the campaign
    already_done: int  # kept from an earlier run
    flown: int  # completed in this run (ok + error + lost)
    errors: int  # rows with status error
    lost: int  # rows with status lost
    wall_s: float


#: worker settings for flights: the statistical profiler samples the task thread's stack every 10 ms, and the
#: event-loop tick (20 ms) and system monitor (0.5 s) wake a second thread that takes the GIL from the flight:
#: work a flight does not need (bench/campaign_bench.py measures what a flight costs on a worker)
WORKER_CONFIG = {"distributed.worker.profile.enabled": False, "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "5s",
                 "distributed.worker.preload": ["campaign.worker_preload"]}  # Ctrl-C: see that module


@contextmanager
def local_cluster(n_workers: int):
    """A loopback LocalCluster of single-threaded worker processes, configured for flights."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(WORKER_CONFIG):  # nannies keep the config for the workers they (re)start
        with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR) as cluster:
            yield cluster


def _open_client(stack: ExitStack, workers: int | None, scheduler: str | None):
    from distributed import Client

    if scheduler is not None:
        return stack.enter_context(Client(scheduler, timeout="30s"))
    cluster = stack.enter_context(local_cluster(workers or os.cpu_count() or 1))
    return stack.enter_context(Client(cluster))


def run_campaign(spec: CampaignSpec, out_dir: Path, *, workers: int | None = None, scheduler: str | None = None,
                 client=None, progress: bool = True, batch_rows: int | None = None, batch_s: float = 10.0,
                 on_row=None) -> RunStats:
    """Fly every flight of ``spec`` not yet in ``out_dir``. ``client``: an open distributed.Client to use."""
    t0 = time.perf_counter()
    store = ResultStore(out_dir, spec)
    done = store.completed()
    todo = [d for d in spec.draws() if d.index not in done]
    stats = {"flown": 0, "errors": 0, "lost": 0}
    if not todo:
        return RunStats(spec.flights, len(done), 0, 0, 0, time.perf_counter() - t0)
    from distributed import as_completed
    from tqdm import tqdm

    with ExitStack() as stack:
        if client is None:
            client = _open_client(stack, workers, scheduler)
        n_workers = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))
        batch = batch_rows or max(4, 2 * n_workers)
        bar = stack.enter_context(tqdm(total=spec.flights, initial=len(done), unit="flight", desc=spec.name,
                                       disable=not progress, dynamic_ncols=True))
        spec_f = client.scatter(spec, broadcast=True, hash=False)
        futures = {client.submit(fly, spec_f, d, key=f"flight-{spec.digest}-{d.index}", retries=0): d
                   for d in todo}
        rows: list[dict] = []
        tracks: list[dict] = []
        last_flush = time.monotonic()
        try:
            for fut in as_completed(futures):
                draw = futures[fut]
                try:
                    result = fut.result()
                    row, track = result.row, result.track
                except Exception as exc:  # noqa: BLE001 - KilledWorker and the like: the flight is lost, not the run
                    row, track = failed_row(spec, draw, "lost", f"{type(exc).__name__}: {exc}".splitlines()[0],
                                            float("nan")), None
                fut.release()
                rows.append(row)
                if track is not None:
                    tracks.append(track)
                stats["flown"] += 1
                stats["errors"] += row["status"] == "error"
                stats["lost"] += row["status"] == "lost"
                if on_row is not None:
                    on_row(row)
                bar.update(1)
                bar.set_postfix(failures=stats["errors"] + stats["lost"], refresh=False)
                if len(rows) >= batch or time.monotonic() - last_flush >= batch_s:
                    store.write(rows, tracks)
                    rows, tracks, last_flush = [], [], time.monotonic()
        finally:
            store.write(rows, tracks)
            for fut in futures:
                if not fut.done():
                    fut.cancel()
    return RunStats(spec.flights, len(done), stats["flown"], stats["errors"], stats["lost"],
                    time.perf_counter() - t0)
