"""``airship-campaign``: Monte Carlo and sensitivity studies over many SITL flights, on Dask.

    airship-campaign run FILE|quick|paper-claims [--out DIR] [--workers N | --scheduler tcp://HOST:PORT]
    airship-campaign report DIR
    airship-campaign check FILE      (validate the campaign file and print what it would fly)

Exit codes: 0 done, 1 the run finished with lost flights (rerun to resume), 2 bad input (one line on stderr),
130 interrupted (Ctrl-C or SIGTERM: the flights finished so far are kept; rerun to resume).
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from pathlib import Path

#: An embedded cluster of more worker processes than this per core only thrashes (each flies one flight at a time).
MAX_WORKERS_PER_CORE = 8


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="airship-campaign", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="fly a campaign (resumes when DIR holds part of it)")
    r.add_argument("campaign", help="campaign TOML file, or a built-in example: quick, paper-claims")
    r.add_argument("--out", type=Path, default=None, help="results folder (default: campaign-out/NAME)")
    g = r.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, help="worker processes of the embedded cluster (default: cores)")
    g.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="join an existing Dask cluster")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--report", action="store_true", help="write the report into DIR/report when done")
    rep = sub.add_parser("report", help="plots, summary.md and summary.json from a results folder")
    rep.add_argument("dir", type=Path)
    rep.add_argument("--out", type=Path, default=None, help="report folder (default: DIR/report)")
    c = sub.add_parser("check", help="validate a campaign file")
    c.add_argument("campaign")
    p.add_argument("-v", "--verbose", action="count", default=0)
    return p


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def _unreachable(url: str, timeout_s: float = 5.0) -> str | None:
    """Why a TCP connection to the scheduler's HOST:PORT fails, or None (Dask itself retries for 30 s)."""
    import socket

    if url.startswith("inproc://"):
        return _no_inproc_listener(url)
    host, sep, port = url.split("://", 1)[1].rpartition(":")
    if not sep or not port.isdigit() or not 0 < int(port) <= 65535:
        return "expected tcp://HOST:PORT"
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=timeout_s).close()
    except OSError as exc:
        return exc.strerror or str(exc) or exc.__class__.__name__
    return None


def _no_inproc_listener(url: str) -> str | None:
    """Why nothing answers at an inproc:// address (only a scheduler in this very process can), or None."""
    why = "no scheduler listens at this inproc:// address in this process; allowed tcp://HOST:PORT"
    try:
        from distributed.comm.inproc import global_manager
    except ImportError:  # pragma: no cover - distributed is a dependency
        return None
    try:
        return None if global_manager.get_listener_for(url[len("inproc://"):]) is not None else why
    except (ValueError, TypeError):  # not IP/PID/N, or another process's address
        return why


def _fail(msg: str) -> int:
    print(f"airship-campaign: {msg}", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2),
                        format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    if args.verbose == 0:  # the embedded scheduler's INFO chatter; read when distributed is imported
        os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")
    from campaign.spec import CampaignError, load_campaign, size_note

    try:
        if args.cmd == "report":
            from campaign.report import write_report

            out = write_report(args.dir, args.out)
            print(f"airship-campaign: report in {out}", file=sys.stderr)
            return 0
        spec = load_campaign(args.campaign)
        note = size_note(spec)
        if note:
            print(f"airship-campaign: warning: {note}", file=sys.stderr)
        if args.cmd == "check":
            print(f"{spec.name}: {spec.flights} flights ({spec.sampler}, {spec.samples} samples), "
                  f"{len(spec.inputs)} inputs, {len(spec.faults)} faults, hash {spec.digest}")
            return 0
        cap = MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)
        if args.workers is not None and not 1 <= args.workers <= cap:
            return _fail(f"--workers must be in [1, {cap}] ({MAX_WORKERS_PER_CORE} per core here; got {args.workers})")
        if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://", "inproc://")):
            return _fail(f"--scheduler expects tcp://HOST:PORT (got {args.scheduler!r})")
        if args.scheduler is not None:
            why = _unreachable(args.scheduler)
            if why:
                return _fail(f"--scheduler {args.scheduler}: {why}")
        from campaign.runner import run_campaign

        signal.signal(signal.SIGTERM, _interrupt)  # like Ctrl-C: finished flights are flushed, the cluster closed
        out = args.out or Path("campaign-out") / spec.name
        stats = run_campaign(spec, out, workers=args.workers, scheduler=args.scheduler,
                             progress=not args.no_progress)
    except CampaignError as exc:
        return _fail(str(exc).splitlines()[0])
    except OSError as exc:
        return _fail(f"{exc.__class__.__name__}: {exc}".splitlines()[0])
    except KeyboardInterrupt:
        print("airship-campaign: interrupted; rerun the same command to resume", file=sys.stderr)
        return 130
    print(f"airship-campaign: {spec.name}: {stats.flights} flights, {stats.already_done} kept from before, "
          f"{stats.flown} flown in {stats.wall_s:.1f} s ({stats.errors} errors, {stats.lost} lost); results in {out}",
          file=sys.stderr)
    if args.report:
        from campaign.report import write_report

        print(f"airship-campaign: report in {write_report(out)}", file=sys.stderr)
    return 1 if stats.lost else 0


if __name__ == "__main__":
    sys.exit(main())
