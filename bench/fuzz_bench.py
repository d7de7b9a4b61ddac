"""Fuzz bench: 10^5 hypothesis cases against the vehicle's ground link and HIL endpoint.

Four targets share the cases equally: ground link messages (valid frames, hostile
field values), ground link bytes (noise, cut/flipped/joined frames), HIL messages,
HIL bytes. After every batch the fuzz_kit invariant is checked: nothing changed on
the vehicle (parameters, mission, phase, armed) without a request it accepted, and
every command got exactly one COMMAND_ACK. Prints cases, failures and cases/s per
target; exits 1 on the first falsified case (hypothesis prints it, shrunk).

    python bench/fuzz_bench.py [--cases 100000] [--seed 1]
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests" / "services")]

from hypothesis import HealthCheck, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import fuzz_kit as fk  # noqa: E402
from mavlink_dialect import mavlink  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=100_000, help="total cases over the four targets")
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args(argv)
    logging.disable(logging.CRITICAL)  # the vehicle reports every hostile frame; the figures are the output
    per = max(1, a.cases // 4)
    cfg = settings(max_examples=per, deadline=None, database=None, suppress_health_check=list(HealthCheck))
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    plant = mavlink.MAVLink(None, srcSystem=1, srcComponent=200)
    ground, hil = fk.GroundFuzz(), fk.HilFuzz()
    count = {"n": 0}

    def counted(fn):
        def run(x):
            count["n"] += 1
            fn(x)
        return run

    g_frames = fk.ground_messages(gcs).map(lambda m: bytes(m.pack(gcs)))
    h_frames = fk.hil_messages(plant).map(lambda m: bytes(m.pack(plant)))
    targets = {
        "ground messages": (st.lists(fk.ground_messages(gcs), min_size=1, max_size=8), counted(ground.run_messages)),
        "ground bytes": (st.lists(fk.mutated(g_frames), min_size=1, max_size=8), counted(ground.run_bytes)),
        "HIL messages": (st.lists(fk.hil_messages(plant), min_size=1, max_size=8),
                         counted(lambda ms: hil.feed([bytes(m.pack(plant)) for m in ms]))),
        "HIL bytes": (st.lists(fk.mutated(h_frames), min_size=1, max_size=8), counted(hil.feed)),
    }
    total_t, total_n, rc = 0.0, 0, 0
    print(f"fuzz bench: {per} cases per target, seed {a.seed}")
    for name, (strategy, fn) in targets.items():
        count["n"] = 0
        test = seed(a.seed)(cfg(given(strategy)(fn)))
        t0 = time.perf_counter()
        try:
            test()
            verdict = "ok"
        except Exception as exc:  # noqa: BLE001 - report and go on to the next target
            verdict = f"FALSIFIED: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
            rc = 1
        dt = time.perf_counter() - t0
        total_t += dt
        total_n += count["n"]
        print(f"  {name:16s} {count['n']:7d} cases (with shrinking) in {dt:6.1f} s = {count['n'] / dt:7.0f}/s  {verdict}")
    ground.probe()
    print(f"  total            {total_n:7d} cases in {total_t:6.1f} s; ground link commands answered after the run: "
          f"{ground.link.stats['acks']} ACKs for {ground.link.stats['commands']} commands; "
          f"bad frames {ground.mem.bad_frames}, truncated datagrams {ground.mem.truncated}")
    hil.close()
    return rc


if __name__ == "__main__":
    sys.exit(main())
