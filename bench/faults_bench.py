"""Fault matrix: every fault kind injected in a short lockstep flight of the default scenario.

``python bench/faults_bench.py [--full]`` prints, per fault: the detection time (first
alarm bit of the case's expected set after onset), the action taken (phase), the peak
true ΔP after onset and the altitude lost (true altitude at onset minus the lowest
after it). ``--full`` flies each case over a full ascent instead (the fault at 10 km).
``tests/firmware/test_fault_matrix.py`` asserts the same cases.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from firmware_sim import alarms as A  # noqa: E402
from firmware_sim.app import Sitl, SitlConfig  # noqa: E402
from firmware_sim.phases import ABORT, ASCENT, HOLD, NAMES  # noqa: E402

ONSET_S = 300.0  # 300 s into the ascent: ~80 m, ΔP settled near 355 Pa
SHORT_S = 600.0
FULL_S = 28_000.0  # a full ascent (7.6 h) and a little hold, before sunset
FULL_ONSET_M = 10_000.0  # full-ascent variant: the fault strikes mid-climb
SENSOR = A.DP_SENSOR_FAULT | A.TEMP_IMPLAUSIBLE | A.ALT_MISMATCH | A.SENSOR_REJECTED | A.SENSOR_TIMEOUT


@dataclass(frozen=True)
class Case:
    name: str
    fault: dict  # one [[faults]] entry (onset added)
    detect: int  # alarm bits, any of which counts as detection (0: not detectable, tolerated)
    within_s: float  # detection deadline after onset
    phases: tuple = (ASCENT, HOLD, ABORT)  # phases allowed at the end
    dp_in_band: bool = True  # true ΔP stays in 300-600 Pa after onset (physics allows it)
    why_not: str = ""  # what the vehicle reports when it does not


def _s(target, kind, **kw):
    return {"target": target, "kind": kind, **kw}


CASES: tuple[Case, ...] = (
    Case("dp stuck", _s("dp_pa", "stuck"), A.DP_SENSOR_FAULT, 60.0, (HOLD,)),
    Case("dp bias +150", _s("dp_pa", "bias", magnitude=150.0), A.DP_SENSOR_FAULT, 10.0, (HOLD,), False,
         "the ECS vents on the biased reading for the 5 s before detection"),
    Case("dp drift +0.5/s", _s("dp_pa", "drift", magnitude=0.5), A.DP_SENSOR_FAULT, 60.0, (HOLD,)),
    Case("dp noise 100", _s("dp_pa", "noise", magnitude=100.0, duration_s=30.0), A.DP_SENSOR_FAULT
         | A.DP_OUT_OF_BAND, 5.0, (HOLD,), False, "the ECS acts on the noisy reading; DP_OUT_OF_BAND reports it"),
    Case("dp dropout", _s("dp_pa", "dropout", duration_s=10.0), A.SENSOR_REJECTED | A.DP_SENSOR_FAULT, 10.0,
         (HOLD,)),
    Case("dp NaN", _s("dp_pa", "nan", duration_s=10.0), A.SENSOR_REJECTED, 10.0, (HOLD,)),
    Case("dp +inf", _s("dp_pa", "nan", magnitude=1.0, duration_s=10.0), A.SENSOR_REJECTED, 10.0, (HOLD,)),
    Case("dp spike +2000", _s("dp_pa", "spike", magnitude=2000.0), A.DP_OUT_OF_BAND | A.SENSOR_REJECTED
         | A.DP_SENSOR_FAULT, 1.0, (ASCENT,)),
    Case("T_air 0 K", _s("t_air_k", "bias", magnitude=-288.0, duration_s=10.0),
         A.TEMP_IMPLAUSIBLE | A.SENSOR_REJECTED, 1.0, (ABORT,), False, "sensor failsafe: abort lowers ΔP"),
    Case("T_He stuck", _s("t_he_k", "stuck"), A.DP_SENSOR_FAULT, 300.0, (HOLD,)),
    Case("GPS alt spike +15 km", _s("gps_altitude_m", "spike", magnitude=15000.0),
         A.ALT_MISMATCH | A.SENSOR_REJECTED, 1.0, (ASCENT,)),
    Case("GPS alt bias +3 km", _s("gps_altitude_m", "bias", magnitude=3000.0), A.ALT_MISMATCH
         | A.SENSOR_REJECTED, 1.0, (ASCENT,)),
    Case("accel NaN", _s("accel_up_mps2", "nan"), A.SENSOR_REJECTED, 10.0, (ABORT,), False,
         "thrust off in ABORT: the airship descends and ΔP falls (no blower)"),
    Case("P_atm drift", _s("p_atm_pa", "drift", magnitude=-20.0), A.ALT_MISMATCH | A.DP_SENSOR_FAULT, 10.0,
         (HOLD, ABORT), False, "read as a ΔP sensor fault: the gas-state ΔP inherits the P_atm error"),
    Case("valve stuck closed", _s("valve", "stuck_closed"), A.VALVE_INEFFECTIVE, 10.0, (ABORT,), False,
         "valve failsafe: abort; the descent lowers ΔP, which cannot be refilled"),
    Case("valve stuck open", _s("valve", "stuck_open"), A.VALVE_INEFFECTIVE, 10.0, (ABORT,), False,
         "air leaves through the open valve: ΔP falls below the band (DP_OUT_OF_BAND)"),
    Case("valve stuck 50 %", _s("valve", "stuck_partial", magnitude=0.5), A.VALVE_INEFFECTIVE, 10.0, (ABORT,),
         False, "a half-open valve vents ΔP below the band"),
    Case("thrust lost", _s("thrust", "lost"), A.THRUST_INEFFECTIVE | A.CLIMB_RUNAWAY, 20.0, (ABORT,), False,
         "no thrust: the heavier-than-air airship descends and ΔP falls"),
    Case("thrust capped 100 N", _s("thrust", "capped", magnitude=100.0), A.THRUST_INEFFECTIVE
         | A.CLIMB_RUNAWAY, 20.0, (ABORT,), False, "thrust below the weight excess: the airship descends"),
    Case("helium leak", _s("helium", "leak", magnitude=0.002), A.DP_SENSOR_FAULT, 10.0, (HOLD, ABORT), False,
         "helium lost: P_in falls, ΔP leaves the band low (read as a ΔP sensor fault)"),
    Case("ballonet air leak", _s("ballonet", "leak", magnitude=0.05), A.VALVE_INEFFECTIVE, 10.0, (ABORT,), False,
         "air lost through the hull (read as the valve leaking): ΔP falls"),
    Case("HIL loss 5 s", _s("hil", "loss", magnitude=1.0, duration_s=5.0), A.SENSOR_TIMEOUT | A.TIME_JUMP, 8.0,
         (ABORT,), False, "no frames: the abort descent lowers ΔP"),
    Case("HIL loss 20 %", _s("hil", "loss", magnitude=0.2, duration_s=60.0), A.FRAME_LOSS, 10.0, (ASCENT,)),
    Case("HIL delay 1 s", _s("hil", "delay", magnitude=1.0, duration_s=60.0), 0, 0.0, (ASCENT,)),
    Case("HIL time -600 s", _s("hil", "time_offset", magnitude=-600.0), A.TIME_JUMP | A.SENSOR_REJECTED, 1.0,
         (ASCENT,)),
    Case("HIL seq +1000", _s("hil", "seq_jump", magnitude=1000.0), A.TIME_JUMP | A.SENSOR_REJECTED, 1.0,
         (ASCENT,)),
)


@dataclass
class CaseResult:
    case: Case
    detected_s: float | None  # after onset
    phase: int
    dp_min_pa: float  # true ΔP after onset
    dp_max_pa: float
    altitude_lost_m: float
    events: list = field(default_factory=list)
    onset_s: float = ONSET_S

    @property
    def dp_in_band(self) -> bool:
        return 300.0 <= self.dp_min_pa and self.dp_max_pa <= 600.0


def run_case(case: Case, *, sim_s: float = SHORT_S, onset_s: float = ONSET_S, until_done: bool = False,
             onset_altitude_m: float | None = None) -> CaseResult:
    """One flight with the case's fault at ``onset_s`` (or on reaching ``onset_altitude_m``)."""
    from plant.scenario import DEFAULT_SCENARIO_PATH

    entry = dict(case.fault, **({"at_altitude_m": onset_altitude_m} if onset_altitude_m is not None
                                else {"at_s": onset_s}))
    lines = [f"{k} = {v!r}" if isinstance(v, str) else f"{k} = {float(v)!r}" for k, v in entry.items()]
    text = DEFAULT_SCENARIO_PATH.read_text() + "\n[[faults]]\n" + "\n".join(lines).replace("'", '"') + "\n"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fault.toml"
        path.write_text(text)
        sitl = Sitl(SitlConfig(scenario=path, until_done=until_done, max_sim_s=sim_s))
    truth: list = []
    plant = sitl.plant.bridge.plant
    sitl.sched.add("truth", 2.0, lambda t_us: truth.append((t_us * 1e-6, plant.state)))
    seen: dict[int, float] = {}
    sitl.vehicle.add_event_listener(lambda sev, text: _note(seen, sitl))
    r = sitl.run()
    if onset_altitude_m is not None:
        onset_s = next((t for t, s in truth if s.altitude_m >= onset_altitude_m), math.inf)
    after = [s for t, s in truth if t >= onset_s]
    h0 = after[0].altitude_m if after else math.nan
    det = [t for bit, t in seen.items() if bit & case.detect and t >= onset_s - 0.5]
    return CaseResult(case, (min(det) - onset_s) if det else None, r.phase,
                      min((s.dp_pa for s in after), default=math.nan), max((s.dp_pa for s in after), default=math.nan),
                      max(0.0, h0 - min((s.altitude_m for s in after), default=h0)), list(r.events), onset_s)


def _note(seen: dict, sitl) -> None:
    flags = sitl.vehicle.alarms.flags
    t = sitl.vehicle.sim_time_s
    bit = 1
    while bit <= flags:
        if flags & bit and bit not in seen:
            seen[bit] = t
        bit <<= 1


def main(argv=None) -> int:
    import logging

    logging.disable(logging.WARNING)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="full ascents (slow)")
    args = ap.parse_args(argv)
    print(f"{'fault':<22} {'detected':>9} {'phase':<7} {'peak dP':>8} {'min dP':>8} {'alt lost':>9}")
    for case in CASES:
        r = run_case(case, sim_s=FULL_S, until_done=True, onset_altitude_m=FULL_ONSET_M) if args.full \
            else run_case(case)
        det = "n/a" if not case.detect else ("never" if r.detected_s is None else f"{r.detected_s:.1f} s")
        print(f"{case.name:<22} {det:>9} {NAMES[r.phase]:<7} {r.dp_max_pa:8.1f} {r.dp_min_pa:8.1f} "
              f"{r.altitude_lost_m:8.1f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
