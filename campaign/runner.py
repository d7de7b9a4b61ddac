"""Run a campaign on Dask distributed: one task per flight, results to Parquet as they complete.

The default is an embedded ``LocalCluster`` (one single-threaded worker process
per core); ``scheduler="tcp://HOST:PORT"`` joins an existing cluster whose
workers run the same installation. The campaign spec (with its base Scenario
object) is scattered to the workers once; each task gets a :class:`Draw`.

A worker that dies costs only the flights it held: the nanny restarts it and the
scheduler re-runs its tasks (up to ``distributed.scheduler.allowed-failures``
times, then the row is recorded as ``lost`` and flown again on the next run).
Rows are flushed every ``batch_rows`` flights (by default 2 per worker, and at most
one part a second) or ``batch_s`` seconds, so a killed run keeps what it finished; a
rerun resumes from the folder.

Flights are submitted in a bounded window, in sample order: at most ``max_in_flight``
(default :data:`IN_FLIGHT_PER_THREAD` per worker thread, at least :data:`MIN_IN_FLIGHT`)
are submitted and not yet recorded; each recorded flight lets the next one in. The draws
are made as they are submitted, so a campaign of a million flights starts flying at
once and neither the client nor the scheduler ever holds more than the window. On an
interrupt the flights still in the window are cancelled in one request.
"""

from __future__ import annotations

import logging
import os
import time
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path

from campaign.spec import CampaignError, CampaignSpec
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


#: flights kept submitted per worker thread: enough that a worker never waits for the scheduler between flights
#: (a one-second flight takes ~20 ms, a round trip a few ms), few enough that client and scheduler stay small
IN_FLIGHT_PER_THREAD = 8
MIN_IN_FLIGHT = 16
#: with the default batch, parts are written at most this often (rows of short flights pile up meanwhile)
MIN_PART_GAP_S = 1.0


class SchedulerError(CampaignError):
    """The scheduler given cannot be joined (one line)."""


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
        try:
            return stack.enter_context(Client(scheduler, timeout="30s"))
        except (OSError, ValueError, TypeError) as exc:  # no listener, unknown scheme, refused, timed out
            why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise SchedulerError(f"--scheduler {scheduler}: cannot join it ({why})") from None
    cluster = stack.enter_context(local_cluster(workers or os.cpu_count() or 1))
    return stack.enter_context(Client(cluster))


def _window(client, given: int | None) -> int:
    if given is not None:
        return max(1, given)
    threads = sum(client.nthreads().values())
    return max(MIN_IN_FLIGHT, IN_FLIGHT_PER_THREAD * threads)


def _results(client, spec: CampaignSpec, finished: list, futures: dict) -> list[tuple[dict, dict | None]]:
    """(row, track) of each finished flight: one gather for all, each on its own when one of them failed."""
    try:
        return [(r.row, r.track) for r in client.gather(finished)]
    except Exception:  # noqa: BLE001 - KilledWorker and the like: see which, below
        pass
    out = []
    for fut in finished:
        try:
            result = fut.result()
            out.append((result.row, result.track))
        except Exception as exc:  # noqa: BLE001 - the flight is lost, not the run
            out.append((failed_row(spec, futures[fut], "lost", f"{type(exc).__name__}: {exc}".splitlines()[0],
                                   float("nan")), None))
    return out


def run_campaign(spec: CampaignSpec, out_dir: Path, *, workers: int | None = None, scheduler: str | None = None,
                 client=None, progress: bool = True, batch_rows: int | None = None, batch_s: float = 10.0,
                 on_row=None, max_in_flight: int | None = None) -> RunStats:
    """Fly every flight of ``spec`` not yet in ``out_dir``. ``client``: an open distributed.Client to use.
    ``max_in_flight``: flights submitted and not yet recorded (default: from the cluster's thread count,
    looked at again every ``batch_s``, so workers that join later get flights too)."""
    t0 = time.perf_counter()
    store = ResultStore(out_dir, spec)
    done = store.completed()
    if len(done) >= spec.flights and all(i in done for i in range(spec.flights)):
        return RunStats(spec.flights, len(done), 0, 0, 0, time.perf_counter() - t0)
    stats = {"flown": 0, "errors": 0, "lost": 0}
    from distributed import as_completed
    from tqdm import tqdm

    with ExitStack() as stack:
        if client is None:
            client = _open_client(stack, workers, scheduler)
        n_workers = max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))
        batch = batch_rows or max(4, 2 * n_workers)
        window = _window(client, max_in_flight)
        bar = stack.enter_context(tqdm(total=spec.flights, initial=len(done), unit="flight", desc=spec.name,
                                       disable=not progress, dynamic_ncols=True))
        spec_f = client.scatter(spec, broadcast=True, hash=False)
        todo = spec.iter_draws(skip=done)  # drawn as submitted: nothing waits for a million draws up front
        futures: dict = {}  # submitted, not yet recorded -> its draw
        pending = as_completed(loop=client.loop)

        def top_up() -> None:
            while len(futures) < window:
                draw = next(todo, None)
                if draw is None:
                    return
                fut = client.submit(fly, spec_f, draw, key=f"flight-{spec.digest}-{draw.index}", retries=0)
                futures[fut] = draw
                pending.add(fut)

        rows: list[dict] = []
        tracks: list[dict] = []
        # the default batch is also at most one part a second: 100k one-second flights were 25k parts
        min_gap_s = 0.0 if batch_rows else MIN_PART_GAP_S
        last_flush = last_window = time.monotonic()
        try:
            top_up()
            for finished in pending.batches():  # every flight finished since the last look: one gather
                for fut, (row, track) in zip(finished, _results(client, spec, finished, futures)):
                    del futures[fut]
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
                now = time.monotonic()
                bar.set_postfix(failures=stats["errors"] + stats["lost"], refresh=False)
                if (len(rows) >= batch and now - last_flush >= min_gap_s) or now - last_flush >= batch_s:
                    store.write(rows, tracks)
                    rows, tracks, last_flush = [], [], now
                if max_in_flight is None and now - last_window >= batch_s:  # workers may have joined or left
                    window, last_window = _window(client, None), now
                top_up()
        finally:
            store.write(rows, tracks)
            left = list(futures)  # finished but not yet recorded too: cancelling those only releases them
            if left:  # one request for all of them (one per future took minutes for 100k of them)
                try:
                    client.cancel(left)
                except Exception as exc:  # noqa: BLE001 - a scheduler already gone: nothing left to cancel
                    log.debug("cancelling %d flights failed: %s", len(left), exc)
    return RunStats(spec.flights, len(done), stats["flown"], stats["errors"], stats["lost"],
                    time.perf_counter() - t0)
