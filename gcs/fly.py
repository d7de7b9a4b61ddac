"""``airship-gcs fly``: start the SITL as a child process and fly a scripted full ascent.

Like sim_vehicle.py beside MAVProxy: the GCS binds ``udpin:127.0.0.1:0`` first,
starts ``python -m firmware_sim --lockstep --until-done --exit-with-parent --gcs
udpout:127.0.0.1:PORT`` (it boots disarmed and waits), and flies the ascent as a
console script (one command table): 10 Hz ENVELOPE_STATUS, upload the profile,
arm, ascend, wait for HOLD. Outputs DIR/flight.tlog, DIR/flight.rrd, DIR/report/,
DIR/sitl.log. The child is always ended, by us or, if we are killed, by its own
parent watch (``--exit-with-parent``: PR_SET_PDEATHSIG on Linux).

``--link-impair loss=0.3,latency_ms=200`` impairs the GCS end of the link in both
directions (:mod:`mavlink_dialect.impair`, on the GCS clock); the client then
retries longer, and the report counts the telemetry gaps and what the impairment
dropped. Exit 1 if the ceiling is not reached, dP leaves its band
(report.summarize), or the SITL dies before the end.
"""

from __future__ import annotations

import logging
import math
import os
import shlex
import signal
import subprocess
import sys
from pathlib import Path

from gcs import trajectory
from gcs.client import ClientError, VehicleClient, load_signing_key
from gcs.clock import WallClock
from gcs.commands import execute
from gcs.flightdata import FlightRecorder
from gcs.report import summarize, to_json, write_report
from gcs.script import run_lines
from gcs.session import Session
from mavlink_dialect.transport import LinkError, open_link

log = logging.getLogger(__name__)
#: Exit status: 1 = the flight failed; 3 = it flew, but its telemetry has gaps longer than
#: linkstats.GAP_DEGRADED_S (DEGRADED); 2 = bad input.
EXIT_CODES = {"OK": 0, "FAILED": 1, "DEGRADED": 3}
#: Take-off at a set simulated time, so that every `fly` gives the same flight: the vehicle waits
#: ARMED (paced in real time) until then. The command is sent one 10 Hz control tick early.
TAKEOFF_SIM_S = 10.0
#: How far (sim seconds) the SITL may run ahead of what this station has read (GCS_PACE_S): about
#: 1,200 datagrams, a third of the 4 MB receive buffer, and over a 200 ms link still RTF 300.
PACE_S = 120.0
TAKEOFF_LEAD_S = 0.1
#: Until take-off the lockstep SITL is paced (a manual vehicle on the ground keeps to the clock): at this
#: multiple of real time the wait ARMED for TAKEOFF_SIM_S takes 2.5 s, which still leaves the set-up (about
#: 0.5 s) room on a busy machine. The flight is the same: it takes off at the same simulated time.
GROUND_SPEEDUP = 4.0


def sitl_command(port: int, out: Path, scenario: Path | None, extra: list[str]) -> list[str]:
    cmd = [
        sys.executable, "-m", "firmware_sim", "--lockstep", "--until-done", "--exit-with-parent",
        "--gcs", f"udpout:127.0.0.1:{port}", "--param-file", str(out / "params.parm"),
        # Lockstep waits for this ground station's TIMESYNC answers: on a busy machine the flight slows
        # down instead of overflowing the station's receive buffer (telemetry gaps, a DEGRADED report).
        "--set", f"GCS_PACE_S={PACE_S:g}", "--speedup", f"{GROUND_SPEEDUP:g}",
    ]
    if scenario is not None:
        cmd += ["--scenario", str(scenario)]
    return cmd + list(extra)


def estimate_ascent_s(profile: trajectory.Profile) -> float:
    prev, total = 0.0, 0.0
    for s in profile.segments:
        total += (s.top_altitude_m - prev) / s.climb_mps
        prev = s.top_altitude_m
    return total * 1.1


class SitlProcess:
    """The SITL child in its own process group, so ending it ends its helpers too."""

    def __init__(self, cmd: list[str], log_path: Path):
        self.log_file = open(log_path, "wb")
        env = dict(os.environ)
        env.setdefault("PYTHONPATH", str(Path(__file__).resolve().parent.parent))
        self.proc = subprocess.Popen(cmd, stdout=self.log_file, stderr=subprocess.STDOUT, start_new_session=True, env=env)
        self.log_path = log_path

    def died(self) -> str | None:
        rc = self.proc.poll()
        if rc is None:
            return None
        tail = self.log_path.read_text(errors="replace").strip().splitlines()[-1:] if self.log_path.exists() else []
        return f"SITL exited with code {rc}" + (f": {tail[0]}" if tail else "")

    def stop(self, grace_s: float = 5.0) -> int | None:
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(grace_s)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
            except ProcessLookupError:
                pass
        self.log_file.close()
        return self.proc.returncode


class _Progress:
    """tqdm bar in simulated seconds since the ascent started."""

    def __init__(self, client: VehicleClient, total_s: float, enabled: bool):
        self.client = client
        self.bar = None
        self._next = 0.0
        self._t0 = math.nan
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=round(total_s), unit="sim s", dynamic_ncols=True, file=sys.stderr)

    def tick(self, now_s: float) -> None:
        if self.bar is None or now_s < self._next:
            return
        self._next = now_s + 0.2
        tel = self.client.telemetry
        t = tel.get("time")
        if math.isnan(t):
            return  # nothing from the vehicle yet: no numbers to show
        if tel.phase_name in ("ASCENT", "DECELERATION", "HOLD") and math.isnan(self._t0):
            self._t0 = t
        if not math.isnan(self._t0):
            self.bar.n = max(0, int(t - self._t0))
            if self.bar.n > self.bar.total or tel.phase_name == "HOLD":  # the estimate was off: HOLD is 100 %
                self.bar.total = max(self.bar.n, 1)
                self.bar.n = self.bar.total if tel.phase_name == "HOLD" else self.bar.n
        alt, dp = tel.get("altitude"), tel.get("dp")
        shown = [tel.phase_name]
        shown += [f"{alt:.0f} m"] if math.isfinite(alt) else []
        shown += [f"dP {dp:.0f} Pa"] if math.isfinite(dp) else []
        self.bar.set_postfix_str(" ".join(shown) + f" lost {self.client.seq.lost}", refresh=False)
        self.bar.refresh()

    def write(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr)
        else:
            print(text, file=sys.stderr)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def fly(a) -> int:
    from gcs.cli import make_logger

    out = Path(a.out)
    profile = trajectory.load_profile(a.profile)  # a bad profile leaves no output folder behind
    if out.exists() and not out.is_dir():
        print(f"airship-gcs fly: --out {out}: exists and is not a folder", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    _remove_stale_outputs(out)
    (out / "profile.toml").write_text(trajectory.to_toml(profile))
    clock = WallClock()
    impair = getattr(a, "link_impair", None)
    url = "udpin:127.0.0.1:0" + (f"?{impair}" if impair else "")
    try:
        link = open_link(url, source_system=255, source_component=190, clock=clock)
    except LinkError as exc:
        print(f"airship-gcs fly: --link-impair: {exc}", file=sys.stderr)
        return 2
    port = link.address[1]
    extra = list(a.sitl_arg)
    key = None
    if getattr(a, "signing_key", None):
        key = load_signing_key(a.signing_key)  # checked before anything starts
        extra += ["--signing-key", str(a.signing_key)]
    sitl = SitlProcess(sitl_command(port, out, a.scenario, extra), out / "sitl.log")
    client = VehicleClient(link, clock, retries=10 if impair else 5)
    if key is not None:
        client.setup_signing(key, send_to_vehicle=False)  # both ends hold the key file
    recorder = FlightRecorder(client.seq)
    client.listeners.append(recorder.on_message)
    s = Session(client)
    progress = _Progress(client, estimate_ascent_s(profile), not a.no_progress)
    s.out = progress.write
    s.stop_check = _health_check(sitl, client, clock)
    failure = interrupted = None
    t_start = clock.monotonic_s()
    s.extra["t_start"] = t_start
    try:
        s.start_tlog(out / "flight.tlog", append=False)  # one log per flight, never two mixed
        logger = make_logger(a, out / "flight.rrd", always_save=True)
        if logger is not None:
            s.attach_rerun(logger)
        client.tick_listeners.append(progress.tick)
        failure = _fly_script(s, profile, a, sitl)
        # --until-done: the SITL ends itself once HOLD has settled; keep logging until it does.
        if failure is None:
            deadline = clock.monotonic_s() + 120
            while sitl.proc.poll() is None and clock.monotonic_s() < deadline:
                if len(client.pump(0.05)) < 64:
                    clock.sleep_s(0.004)
            _drain(client, clock)
            s.extra.setdefault("wall_marks", {})["sitl_exit"] = clock.monotonic_s() - t_start
            if sitl.proc.returncode not in (0, None):
                failure = sitl.died()
    except ClientError as exc:
        failure = str(exc)
    except KeyboardInterrupt:  # Ctrl-C: stop the SITL, close the tlog, still say what was flown
        failure = interrupted = "interrupted (SIGINT)"
    finally:
        wall_s = clock.monotonic_s() - t_start
        progress.close()
        s.close()
        link.close()
        rc_sitl = sitl.stop()
    import resource

    cpu_gcs = resource.getrusage(resource.RUSAGE_SELF)
    cpu_sitl = resource.getrusage(resource.RUSAGE_CHILDREN)
    t_post = clock.monotonic_s()
    fd = recorder.flight()
    fd.system = client.telemetry.system  # the vehicle the station followed (0: none heard)
    if a.no_report or interrupted:
        summary = summarize(fd, ceiling_m=profile.ceiling_m)
    else:
        summary = write_report(out / "flight.tlog", out / "report", ceiling_m=profile.ceiling_m, flight=fd)
    sim_s = float(fd.t_s[-1]) if len(fd) else 0.0
    summary.update(wall_s=wall_s, sim_s=sim_s, real_time_factor=sim_s / wall_s if wall_s > 0 else None,
                   live_link={**client.seq.report(), "envelope_missing": client.envelope_gaps.missing,
                              "envelope_gaps": client.envelope_gaps.gaps},
                   sitl_exit_code=rc_sitl,
                   report_wall_s=clock.monotonic_s() - t_post,
                   wall_marks_s=s.extra.get("wall_marks", {}),
                   cpu_s={"gcs": cpu_gcs.ru_utime + cpu_gcs.ru_stime, "sitl": cpu_sitl.ru_utime + cpu_sitl.ru_stime},
                   files_bytes={p.name: p.stat().st_size for p in (out / "flight.tlog", out / "flight.rrd") if p.exists()},
                   fast_decoded=link.codec.fast, slow_decoded=link.codec.slow,
                   link_impairment={"options": impair or "", **link.impair_stats})
    if failure:
        summary["ok"] = False
        summary["status"] = "FAILED"
        summary["failures"] = [failure] + summary.get("failures", [])
    (out / "fly.json").write_text(to_json(summary))
    lost = client.seq.lost + client.envelope_gaps.missing
    status = summary.get("status", "OK" if summary["ok"] else "FAILED")
    print(f"flight {status}: sim {sim_s / 3600:.2f} h in {wall_s:.1f} s wall "
          f"(RTF {summary['real_time_factor'] or 0:.0f}); telemetry received {client.seq.received}, lost {client.seq.lost} "
          f"(sequence gaps), {client.envelope_gaps.missing} ENVELOPE_STATUS missing (time gaps)")
    for f in summary.get("failures", []):
        print(f"  - {f}")
    for g in summary.get("telemetry_gaps", []):
        print(f"  - telemetry gap {g['start_s']:.1f}-{g['end_s']:.1f} s sim time ({g['duration_s']:.1f} s, "
              f"{g['missing']} ENVELOPE_STATUS missing)")
    if client.seq.restarts:
        print(f"  warning: the vehicle restarted {client.seq.restarts} time(s) (boot time went backwards)")
    if lost:
        print(f"  warning: {lost} telemetry frames lost")
    if impair:
        st = link.impair_stats
        print(f"  link impairment {impair}: dropped {st['rx']['dropped']} of {st['rx']['packets']} datagrams in, "
              f"{st['tx']['dropped']} of {st['tx']['packets']} out")
    for sender in client.seq.frozen_senders:
        print(f"  warning: sender {sender} never advances its MAVLink sequence number, so sequence gaps "
              "cannot be counted for it; ENVELOPE_STATUS time gaps are counted instead")
    if interrupted:
        return 130
    if rc_sitl == 2 and client.seq.received == 0:
        return 2  # the SITL refused its input (bad scenario, URL ...): bad input, not a failed flight
    return EXIT_CODES[status]


def _remove_stale_outputs(out: Path) -> None:
    """A previous flight's report, recording and fly.json in ``out`` would describe that flight beside this
    one's tlog. Only files fly itself writes are removed."""
    stale = [out / "fly.json", out / "flight.rrd"]
    rep = out / "report"
    if rep.is_dir():
        stale += [*rep.glob("fig*.png"), rep / "summary.md", rep / "summary.json"]
    for p in stale:
        if p.is_file():
            log.info("removing %s from an earlier flight", p)
            p.unlink()


def _wait_sim_time(c: VehicleClient, t_s: float, sitl: SitlProcess) -> str | None:
    """Pump until the vehicle's clock reads ``t_s`` (ENVELOPE_STATUS time), polling finely so that the
    command that follows reaches the vehicle within the same control tick whatever the wall clock."""
    t = c.telemetry.get("time")
    if t >= t_s:
        log.warning("take-off at %.1f s sim time instead of %.1f s: set-up took longer; this flight will "
                    "not repeat bit for bit", t, TAKEOFF_SIM_S)
        return None
    while not c.telemetry.get("time") >= t_s:
        err = sitl.died()
        if err:
            return err
        c.pump(0.002)
    return None


#: After the SITL ends by itself, its last frames may still be on the way (a delayed link): wait for this much quiet.
DRAIN_QUIET_S = 2.0


def _health_check(sitl: SitlProcess, client: VehicleClient, clock):
    """A failure line, or None. A SITL that ended with code 0 (--until-done) is a failure only once the link has
    been quiet for DRAIN_QUIET_S without the awaited state showing up: on a delayed link its last telemetry arrives
    after it has exited."""
    def check() -> str | None:
        if client.telemetry.phase_name == "ABORT":
            return "vehicle in ABORT"
        rc = sitl.proc.poll()
        if rc is None or (rc == 0 and clock.monotonic_s() - client.last_rx_s < DRAIN_QUIET_S):
            return None
        return sitl.died()

    return check


def _drain(client: VehicleClient, clock, limit_s: float = 30.0) -> None:
    """Pump until the link has been quiet for DRAIN_QUIET_S (at most ``limit_s``)."""
    t_end = clock.monotonic_s() + limit_s
    while clock.monotonic_s() < t_end and clock.monotonic_s() - client.last_rx_s < DRAIN_QUIET_S:
        client.pump(0.05)


def _fly_script(s: Session, profile: trajectory.Profile, a, sitl: SitlProcess) -> str | None:
    c = s.client
    marks = s.extra.setdefault("wall_marks", {})
    t0 = s.extra.get("t_start", c.clock.monotonic_s())  # wall marks count from the SITL's start
    deadline_hb = c.clock.monotonic_s() + 60
    while c.target_system == 0:
        err = sitl.died()
        if err:
            return err
        if c.clock.monotonic_s() > deadline_hb:
            return "no heartbeat from the SITL within 60 s"
        c.pump(0.05)
    marks["heartbeat"] = c.clock.monotonic_s() - t0
    streams = []
    for name, hz in getattr(a, "stream", []):  # checked by the argument parser
        streams.append(f"interval {name} {hz}")
    lines = [
        f"interval ENVELOPE_STATUS {a.envelope_rate:g}",
        *streams,
        "wait dp>0 timeout=30",  # sensors are flowing
        "param get M_S_KG", "param get M_HE_KG", "param get HULL_VOL_M3",  # in the tlog: the report's buoyancy
        f"mission upload {shlex.quote(str(a.profile))}",
    ]
    if run_lines(s, lines):
        return "setup failed (see above)"
    # Pre-arm checks may need a few sensor frames: retry arm briefly.
    for _ in range(20):
        res = execute(s, "arm")
        if res.ok:
            break
        c.wait_message(lambda m: False, 0.25)
    else:
        return f"arm refused: {res.text}"
    s.out("> arm\nACCEPTED")
    late = _wait_sim_time(c, TAKEOFF_SIM_S - TAKEOFF_LEAD_S, sitl)
    if late is not None:
        return late
    if run_lines(s, [f"ascend {profile.ceiling_m:g}"]):
        return "takeoff refused"
    marks["takeoff_sim_s"] = c.telemetry.get("time")
    marks["takeoff"] = c.clock.monotonic_s() - t0
    if run_lines(s, [f"wait phase==HOLD timeout={a.timeout:g}"]):
        return "ascent did not reach HOLD"
    marks["hold"] = c.clock.monotonic_s() - t0
    return None
