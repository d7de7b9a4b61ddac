"""Command line for engineers: ``python -m plant`` / ``airship-plant``.

Subcommands: atmosphere, sun, budget, open-loop, hil and hil-check (delegated
lazily to plant.hil and plant.hilcheck, imported only when used).  ``--json`` gives
machine-readable output; bad arguments exit 2 with a one-line message, Ctrl-C 130 with one line.
"""
from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime
from typing import List, Optional

from plant.argtypes import SEED, ranged

PROG = "airship-plant"


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage block) and exit code 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise _UsageError(f"{self.prog}: error: {message}")


class _UsageError(Exception):
    pass


def _aware_time(text: str) -> datetime:
    try:
        t = datetime.fromisoformat(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid time {text!r}; expected ISO-8601 with UTC offset") from None
    if t.tzinfo is None:
        raise argparse.ArgumentTypeError(f"time {text!r} has no UTC offset; e.g. 2026-09-23T12:00:00+08:00")
    from plant.sun import VALID_TEXT, in_valid_range
    if not in_valid_range(t):
        raise argparse.ArgumentTypeError(f"time {text!r} outside {VALID_TEXT}, where the sun model holds")
    return t


def build_parser() -> _Parser:
    p = _Parser(prog=PROG, description="Airship plant tools (paper physics, corrected).")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    common = _Parser(add_help=False)
    common.add_argument("--json", action="store_true", help="machine-readable output")

    a = sub.add_parser("atmosphere", parents=[common], help="P, rho, T at an altitude")
    a.add_argument("--altitude-m", type=ranged(-2000.0, 86000.0), required=True)
    a.add_argument("--model", choices=("paper", "isa1976"), default="isa1976")

    s = sub.add_parser("sun", parents=[common], help="solar position and eq 16-19 fluxes")
    s.add_argument("--lat-deg", type=ranged(-90.0, 90.0), required=True)
    s.add_argument("--lon-deg", type=ranged(-180.0, 180.0), required=True)
    s.add_argument("--time", type=_aware_time, required=True, help="ISO-8601 with UTC offset")
    s.add_argument("--altitude-m", type=ranged(-2000.0, 86000.0), default=0.0)
    s.add_argument("--model", choices=("paper", "isa1976"), default="isa1976", help="atmosphere for eq 17")
    s.add_argument("--transmittance", type=ranged(0.01, 1.0), default=0.65)
    s.add_argument("--albedo", type=ranged(0.0, 1.0), default=0.3)

    b = sub.add_parser("budget", parents=[common], help="mass budget of a scenario (eq 1, 2, 9, 10, 20)")
    b.add_argument("--scenario", default=None, help="scenario TOML (default: plant/scenarios/default.toml)")

    o = sub.add_parser("open-loop", parents=[common], help="run the plant with constant actuators")
    o.add_argument("--scenario", default=None)
    o.add_argument("--valve-opening", type=ranged(0.0, 1.0), required=True)
    o.add_argument("--thrust-n", type=ranged(0.0, 1e6), required=True)
    o.add_argument("--duration-s", type=ranged(0.0, 86400.0 * 2), required=True)
    o.add_argument("--dt-s", type=ranged(1e-3, 10.0), default=0.1)
    o.add_argument("--seed", type=SEED, default=0)

    sub.add_parser("hil", help="hardware-in-the-loop bridge (plant.hil)", add_help=False)
    sub.add_parser("hil-check", help="acceptance tests of a flight computer over HIL (plant.hilcheck)", add_help=False)
    return p


def _emit(result: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(result, indent=2, default=str))
    else:
        width = max(len(k) for k in result)
        for k, v in result.items():
            print(f"{k:<{width}}  {v:.6g}" if isinstance(v, float) else f"{k:<{width}}  {v}")


def _atmosphere(args) -> dict:
    from plant import atmosphere
    p, t, rho = atmosphere.model_function(args.model)(args.altitude_m)
    return {"altitude_m": args.altitude_m, "model": args.model, "pressure_pa": p, "density_kgm3": rho,
            "temperature_k": t}


def _sun(args) -> dict:
    from plant import atmosphere, sun
    pos = sun.solar_position_at(args.time, args.lat_deg, args.lon_deg)
    p_atm, t_atm, _ = atmosphere.model_function(args.model)(args.altitude_m)
    flux = sun.solar_fluxes(pos.elevation_deg, p_atm, sun.day_of_year(args.time),
                            sun.SolarFluxParams(transmittance=args.transmittance, albedo=args.albedo))
    return {"elevation_deg": pos.elevation_deg, "azimuth_deg": pos.azimuth_deg, "direct_wm2": flux.direct_wm2,
            "diffuse_wm2": flux.diffuse_wm2, "reflected_wm2": flux.reflected_wm2,
            "ambient_ir_wm2": sun.ambient_infrared_wm2(t_atm)}


def _budget(args) -> dict:
    from plant.dynamics import net_buoyancy_n
    from plant.scenario import load_scenario
    sc = load_scenario(args.scenario)
    rho0 = sc.initial_atmosphere[2]
    return {"scenario": sc.name, "volume_m3": sc.volume_m3, "helium_kg": sc.helium_kg,
            "helium_eq9_kg": sc.helium_eq9_kg, "structure_kg": sc.masses.structure_kg,
            "air_initial_kg": sc.air_initial_kg, "total_initial_kg": sc.total_initial_kg,
            "net_buoyancy_initial_n": net_buoyancy_n(rho0, sc.volume_m3, sc.total_initial_kg,
                                                     sc.dynamics.gravity_mps2)}


def _open_loop(args) -> dict:
    from plant import ActuatorInput, Plant
    from plant.scenario import load_scenario
    plant = Plant(load_scenario(args.scenario), seed=args.seed)
    act = ActuatorInput(args.valve_opening, args.thrust_n)
    n = int(round(args.duration_s / args.dt_s))
    for _ in range(n):
        plant.step(args.dt_s, act)
    rest = args.duration_s - n * args.dt_s
    if rest > 1e-9:
        plant.step(rest, act)
    return plant.state.as_dict()


def _hil(command: str, argv: List[str]) -> int:
    parser = _Parser(prog=f"{PROG} {command}")
    # Imported now, before a link is open: a Ctrl-C during its first import (the plant's, later) is lost.
    import numpy.random  # noqa: F401
    try:  # lazy: only these subcommands need the link and the dialect
        if command == "hil":
            from plant import hil_serve as adapter
        else:
            from plant import hilcheck as adapter
    except ImportError as exc:
        raise _UsageError(f"{PROG} {command}: error: the HIL adapter is not available ({exc})") from None
    adapter.add_arguments(parser)
    args = parser.parse_args(argv)
    rc = adapter.run(args)
    return int(rc or 0)


def main(argv: Optional[List[str]] = None) -> int:
    try:
        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C is how an open-loop run or a HIL session is stopped: no traceback
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


def _main(argv: Optional[List[str]]) -> int:
    from plant.scenario import ScenarioError
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] in ("hil", "hil-check"):
            return _hil(argv[0], argv[1:])
        args = build_parser().parse_args(argv)
        handler = {"atmosphere": _atmosphere, "sun": _sun, "budget": _budget, "open-loop": _open_loop}
        _emit(handler[args.command](args), args.json)
        return 0
    except _UsageError as exc:
        print(str(exc).splitlines()[0] if str(exc) else f"{PROG}: error", file=sys.stderr)
        return 2
    except ScenarioError as exc:
        print(f"{PROG}: error: {exc}".splitlines()[0], file=sys.stderr)
        return 2
