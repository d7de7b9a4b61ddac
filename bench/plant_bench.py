"""Plant speed bench.

For each grid (12x24 and 24x48): 8 simulated hours at a 0.1 s step with the valve
and thrust following a scripted schedule; prints steps/s, the real-time factor
and peak memory (each grid runs in its own process so ru_maxrss is per grid),
then how the step cost splits between radiation, convection, gas and dynamics
(each part timed in isolation with the plant's own inputs and multiplied by how
often the plant called it).

Usage:  PYTHONPATH=. python bench/plant_bench.py [--hours 8] [--grids 12x24,24x48]
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

TARGET_WALL_S = 10.0
TARGET_MEM_MB = 300.0


def make_schedule():
    """Scripted actuators: the valve swings slowly, thrust steps down after 1 h (deterministic)."""
    from plant.state import ActuatorInput

    def schedule(t_s: float):
        return ActuatorInput(0.25 + 0.1 * math.sin(t_s / 600.0), 300.0 if t_s < 3600.0 else 285.0)
    return schedule


def _time_per_call(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def split_costs(plant) -> dict:
    """Seconds spent per part over the run, from isolated timings x call counts."""
    import numpy as np
    from plant import convection, membrane as mem, sun
    from plant.dynamics import drag_coefficient

    m = plant.membrane
    sc = plant.scenario
    film = plant.film_temperatures_k().reshape(-1)
    s = plant.state
    coupling = plant._coupling
    n_fast_evals = 2 * plant.counters["fast_steps"]  # Heun: two evaluations per step
    n_th = plant.counters["thermal_updates"]
    n_sun = plant.counters["sun_updates"]

    def radiation():
        t2 = film * film
        m.exchange.apply(sun.SIGMA_WM2K4 * (t2 * t2))

    def convection_part():
        t_mean = float(film @ m.mesh.area_m2) / m.area_total_m2
        dt_out = float(m.mesh.area_m2 @ np.abs(film - s.t_atm_k)) / m.area_total_m2
        convection.outer_coefficient_wm2k(dt_out, t_mean, s.t_atm_k, s.p_atm_pa, abs(s.climb_mps),
                                          m.equivalent_diameter_m, natural=m.outer_natural, forced=m.outer_forced)
        g = sc.gas
        mem.inner_coupling(m, film, s.t_air_k, s.t_he_k, s.p_in_pa, s.v_air_m3, g.r_air_jkgk, g.cp_air_jkgk,
                           g.r_he_jkgk, g.cp_he_jkgk)

    def film_rest():
        flux = sun.solar_fluxes(s.sun_elevation_deg, s.p_atm_pa, 266)
        q = mem.solar_absorbed_wm2(m, plant._cos_direct, flux)
        inside = coupling.g_air_wm2k * (s.t_air_k - film)
        mem.advance_film(film, inside, q, np.zeros_like(film) + 0.01, 5.0, m.heat_capacity_jm2k)

    from plant.atmosphere import sutherland_viscosity_pas
    from plant.model import rates

    x, u, params = plant._x, plant._u, plant._p
    atm = params.atmosphere

    def fast_model():
        rates(0.0, x, u, params)

    def dynamics_part():
        # The eq 20-23 share of rates(): atmosphere lookup, Cd(Re), buoyancy, drag, acceleration.
        h, v, m_air, _, _, m_he = x
        p, t, rho = atm(h)
        mass = m_air + m_he + params.m_s_kg
        av = abs(v)
        cd = drag_coefficient(rho * av * params.length_m / sutherland_viscosity_pas(t))
        buoy = (rho * params.volume_m3 - mass) * params.g_mps2
        drag = 0.5 * rho * v * av * params.ref_area_m2 * cd
        return (buoy - drag + u[1]) / mass  # u[1]: FastInput.thrust_n

    def sun_part():
        sun.solar_position(2_461_306.5, sc.site.latitude_deg, sc.site.longitude_deg)

    return {
        "radiation": _time_per_call(radiation, 400) * n_th,
        "convection": _time_per_call(convection_part, 400) * n_th,
        "film_solar_update": _time_per_call(film_rest, 400) * n_th,
        "gas_valve_eq29_33": (_time_per_call(fast_model, 100_000) - _time_per_call(dynamics_part, 100_000))
        * n_fast_evals,
        "dynamics_atm_eq20_23": _time_per_call(dynamics_part, 100_000) * n_fast_evals,
        "sun_position": _time_per_call(sun_part, 2000) * n_sun,
    }


def child(rows: int, cols: int, hours: float, dt_s: float) -> dict:
    from plant import Plant, load_scenario
    sc = load_scenario()
    sc = dataclasses.replace(sc, membrane=dataclasses.replace(sc.membrane, rows=rows, cols=cols))
    t0 = time.perf_counter()
    plant = Plant(sc)
    setup_s = time.perf_counter() - t0
    n = int(round(hours * 3600.0 / dt_s))
    step = plant.step
    schedule = make_schedule()
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n):
        step(dt_s, schedule(k * dt_s))
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    s = plant.state
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"grid": f"{rows}x{cols}", "steps": n, "dt_s": dt_s, "setup_s": setup_s, "wall_s": wall, "cpu_s": cpu,
            "load_avg": os.getloadavg()[0],
            "steps_per_s": n / wall, "rtf": n * dt_s / wall, "peak_mb": peak_mb,
            "thermal_step_s": sc.membrane.thermal_step_s, "counters": plant.counters,
            "final": {"altitude_m": s.altitude_m, "dp_pa": s.dp_pa, "t_he_k": s.t_he_k},
            "split_s": split_costs(plant)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=8.0)
    ap.add_argument("--dt-s", type=float, default=0.1)
    ap.add_argument("--grids", default="12x24,24x48")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        r, c = (int(v) for v in args.child.split("x"))
        print(json.dumps(child(r, c, args.hours, args.dt_s)))
        return 0
    ok = True
    for grid in args.grids.split(","):
        out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--child", grid, "--hours",
                              str(args.hours), "--dt-s", str(args.dt_s)], capture_output=True, text=True)
        if out.returncode != 0:
            print(out.stderr, file=sys.stderr)
            return 1
        d = json.loads(out.stdout.strip().splitlines()[-1])
        print(f"grid {d['grid']}: {d['steps']} steps of {d['dt_s']} s ({args.hours:g} h simulated), "
              f"thermal step {d['thermal_step_s']} s")
        print(f"  wall {d['wall_s']:.2f} s (+ setup {d['setup_s']:.2f} s, process CPU {d['cpu_s']:.2f} s, "
              f"load avg {d['load_avg']:.1f})  steps/s {d['steps_per_s']:,.0f}  "
              f"real-time factor {d['rtf']:,.0f}  peak RSS {d['peak_mb']:.0f} MB")
        print(f"  final: h = {d['final']['altitude_m']:.0f} m, dP = {d['final']['dp_pa']:.1f} Pa; "
              f"updates: {d['counters']}")
        total = d["wall_s"]
        split = d["split_s"]
        other = total - sum(split.values())
        print("  step-cost split (per simulated step, share of wall):")
        for name, sec in list(split.items()) + [("integrator+step()+schedule", other)]:
            print(f"    {name:<28} {sec / d['steps'] * 1e6:7.2f} us  {100 * sec / total:5.1f} %")
        if args.hours == 8.0 and d["grid"] == "24x48":
            met = d["wall_s"] < TARGET_WALL_S and d["peak_mb"] < TARGET_MEM_MB
            ok = ok and met
            print(f"  target (< {TARGET_WALL_S:g} s wall, < {TARGET_MEM_MB:g} MB): {'MET' if met else 'MISSED'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
