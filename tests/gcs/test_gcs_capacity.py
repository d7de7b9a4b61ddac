"""issue #5 §7: the live GCS pipeline (fast link, tlog, Rerun, recorder) keeps up with the message rate of
a 1000x lockstep flight (~20k msg/s) without losing telemetry; synthetic paced sender, no SITL."""

from __future__ import annotations

import importlib.util
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench" / "e2e_bench.py"


def test_gcs_keeps_up_at_20k_msgs_per_second():
    spec = importlib.util.spec_from_file_location("e2e_bench", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    r = bench.gcs_capacity(20000, 2.0)
    assert r["sent"] == 40000
    assert r["received"] == r["sent"], r
    assert r["seq_lost"] == 0 and r["envelope_missing"] == 0
