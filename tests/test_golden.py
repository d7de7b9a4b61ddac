"""Golden flights: the default and paper scenarios under lockstep in-process SITL stay bit-identical.

Each case flies the in-process SITL (seed 0) and compares with ``tests/golden/*.json``:

* every summary field except the wall-clock ones, floats compared through ``repr``;
* the plant's true state sampled every 60 s of simulated time (the first
  ``Plant.step`` that reaches each multiple), as a SHA-256 over the ``repr`` of
  every field, plus a readable copy every 600 s so a failure names the first
  field and time that moved.

A deliberate change of behaviour re-records the files (and says why in the commit):
``python tests/test_golden.py --record``.

The last digits of a flight depend on the CPU's numeric kernels, not only on the code: OpenBLAS picks its
dot-product kernel per CPU (a Haswell and a SkylakeX kernel sum in different orders), and NumPy picks
AVX-512 code paths for its transcendental functions where the CPU has them. Each flight therefore runs in
a child process with both pinned to the x86-64-v3 (AVX2 + FMA) kernels (``PINNED_NUMERICS``), which every
x86-64 CPU since 2015 runs, AVX-512 ones included; the files are recorded the same way. On a CPU without
them the cases are skipped with the reason.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden"
PAPER = ROOT / "plant" / "scenarios" / "paper.toml"
SAMPLE_S = 60.0
READABLE_EVERY = 10  # one readable sample in ten
WALL_FIELDS = ("wall_s", "real_time_factor")

# name -> (scenario path or None for the default, simulated seconds, until_done)
CASES = {
    "default_1h": (None, 3600.0, True),
    "paper_1h": (PAPER, 3600.0, True),
    "default_full": (None, 10 * 3600.0, True),
    "paper_full": (PAPER, 10 * 3600.0, True),
}
FAST = ("default_1h", "paper_1h")
#: Environment of the child process that flies a case: the numeric kernels every x86-64-v3 CPU runs.
PINNED_NUMERICS = {"OPENBLAS_CORETYPE": "Haswell", "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}
SLOW = ("default_full", "paper_full")


def _reprs(value):
    """JSON-able copy with every float as its repr (exact), recursively."""
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, dict):
        return {k: _reprs(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_reprs(v) for v in value]
    return value


def fly(name: str) -> dict:
    """Fly one case and return its fingerprint record."""
    from firmware_sim.app import SitlConfig, run_sitl
    from plant.plant import Plant

    scenario, max_sim_s, until_done = CASES[name]
    samples: list[dict] = []
    original = Plant.step

    def step(self, dt_s, actuators):
        original(self, dt_s, actuators)
        if self.time_s >= len(samples) * SAMPLE_S - 1e-6:
            samples.append(_reprs(self.state.as_dict()))

    Plant.step = step
    try:
        r = run_sitl(SitlConfig(scenario=scenario, until_done=until_done, max_sim_s=max_sim_s, seed=0))
    finally:
        Plant.step = original
    summary = {k: v for k, v in r.summary.items() if k not in WALL_FIELDS}
    digest = hashlib.sha256(json.dumps(samples, sort_keys=True).encode()).hexdigest()
    return {"case": name, "sim_s": repr(r.sim_s), "phase": r.phase, "alarms_ever": r.alarms_ever,
            "mission_done": r.mission_done, "summary": _reprs(summary), "state_samples": len(samples),
            "state_sha256": digest, "state_readable": samples[::READABLE_EVERY]}


def _pinned_kernels_missing() -> str:
    """Why this CPU cannot run the pinned kernels, or "" when it can."""
    import platform

    if platform.machine().lower() not in ("x86_64", "amd64"):
        return f"golden flights are recorded with x86-64 numeric kernels; this is {platform.machine()}"
    from numpy._core._multiarray_umath import __cpu_features__

    missing = [f for f in ("AVX2", "FMA3") if not __cpu_features__.get(f)]
    return f"this CPU lacks {', '.join(missing)} (the pinned numeric kernels)" if missing else ""


def fly_pinned(name: str) -> dict:
    """``fly(name)`` in a child process whose numeric kernels are pinned (see the module docstring)."""
    env = {**os.environ, **PINNED_NUMERICS}
    p = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--fly", name], env=env, cwd=ROOT,
                       capture_output=True, text=True, timeout=3600)
    assert p.returncode == 0, f"{name}: the child flight failed:\n{p.stderr[-3000:]}"
    return json.loads(p.stdout.splitlines()[-1])


def _check(name: str) -> None:
    why = _pinned_kernels_missing()
    if why:
        pytest.skip(why)
    path = GOLDEN / f"{name}.json"
    want = json.loads(path.read_text())
    got = fly_pinned(name)
    for key in ("sim_s", "phase", "alarms_ever", "mission_done", "state_samples"):
        assert got[key] == want[key], f"{name}: {key} {got[key]!r} != golden {want[key]!r}"
    for key, value in want["summary"].items():
        assert got["summary"].get(key) == value, f"{name}: summary {key} {got['summary'].get(key)!r} != {value!r}"
    assert list(got["summary"]) == list(want["summary"]), f"{name}: summary fields changed"
    for g, w in zip(got["state_readable"], want["state_readable"]):
        for key, value in w.items():
            assert g.get(key) == value, f"{name}: state {key} at t={w['time_s']} s: {g.get(key)!r} != {value!r}"
    assert got["state_sha256"] == want["state_sha256"], f"{name}: state fingerprint changed between samples"


@pytest.mark.parametrize("name", FAST)
def test_golden_short_flight(name):
    _check(name)


@pytest.mark.slow
@pytest.mark.parametrize("name", SLOW)
def test_golden_full_ascent(name):
    _check(name)


def _record(names) -> None:
    GOLDEN.mkdir(parents=True, exist_ok=True)
    for name in names:
        rec = fly_pinned(name)
        (GOLDEN / f"{name}.json").write_text(json.dumps(rec, indent=1) + "\n")
        print(f"recorded {name}: {rec['state_samples']} samples, sim {rec['sim_s']} s")


if __name__ == "__main__":
    sys.path[0] = str(ROOT)  # not tests/: its plant/ folder would shadow the package
    if sys.argv[1:2] == ["--fly"] and len(sys.argv) == 3 and sys.argv[2] in CASES:
        print(json.dumps(fly(sys.argv[2])))  # the last line of stdout is the record (the flight may log)
    elif sys.argv[1:2] == ["--record"] and set(sys.argv[2:]) <= set(CASES):
        _record(sys.argv[2:] or list(CASES))
    else:
        sys.exit(f"usage: python tests/test_golden.py --record [CASE ...]   (cases: {', '.join(CASES)})")
