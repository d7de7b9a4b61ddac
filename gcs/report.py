"""``airship-gcs report FILE.tlog --out DIR``: the paper's figures 6-16 and headline numbers.

``--compare OTHER.tlog`` sets a second flight beside the first: its lines go on the same
figures (dashed) and its numbers into a second column. The telemetry does not say which
plant model flew (the vehicle never learns it), so each flight is named by its label:
``--label`` / ``--compare-label``, by default the file's name (its folder for a ``fly``
DIR/flight.tlog).

One vehicle and one boot are reported: the first vehicle heard (or ``--system``), and of a tlog
appended to over several boots the last, with the earlier ones' results counted (a failed one
fails the report). The ceiling is the one the vehicle took off for (its phase text), or
``--ceiling``; time to ceiling is takeoff to the first sample within HOLD_TOL_M of it, as the
SITL's own summary counts it.

Headline numbers sit beside the paper's claims (§5.2): ceiling 20 km within 8 h;
dP within the 340-420 Pa band after the first 10 minutes (300-600 Pa before);
thrust within its 0-1000 N range; "supercool" T_air < T_He < T_atm. "After the
first 10 minutes" is measured from the start of the ascent (first ASCENT phase).
Power uses gcs.power.PropellerModel (stated in the summary).
"""

from __future__ import annotations

import json
import logging
import math
import re
from dataclasses import asdict
from pathlib import Path

import numpy as np

from gcs.flightdata import FlightData, load_flight
from gcs.linkstats import GAP_DEGRADED_S, gaps_from_times
from gcs.power import PropellerModel
from gcs.telemetry import PHASE_NAMES, alarm_text
from mavlink_dialect import mavlink

log = logging.getLogger(__name__)


class ReportError(ValueError):
    """A flight file the report cannot use (one line)."""

SETTLE_S = 600.0
TARGET_BAND = (340.0, 420.0)
SAFE_BAND = (300.0, 600.0)
PAPER_CLAIMS = {
    "time_to_ceiling_h": "< 8 h to 20 km (Fig 6)",
    "dp_band": "dP kept in the safe range; reference 500 -> 350 Pa (eq 34, Fig 9)",
    "thrust": "0-1000 N actuator (Fig 13)",
    "thermal": "supercool: T_air < T_He < T_atm throughout (Figs 15-16)",
}


def _first(mask: np.ndarray) -> int | None:
    idx = np.flatnonzero(mask)
    return int(idx[0]) if idx.size else None


#: The vehicle's takeoff text (firmware phase change): "phase ARMED -> ASCENT: ceiling 150 m".
_CEILING_TEXT = re.compile(r"-> ASCENT: ceiling (\d+(?:\.\d+)?) m")
#: The vehicle's default HOLD_TOL_M: the ceiling counts as reached within this distance.
HOLD_TOL_DEFAULT_M = 10.0


def vehicle_ceiling_m(fd: FlightData) -> float | None:
    """The ceiling the vehicle last took off for, from its own phase text; None when the log does not say."""
    found = [float(m.group(1)) for _, _, text in fd.statustexts if (m := _CEILING_TEXT.search(text))]
    return found[-1] if found else None


def summarize(fd: FlightData, *, ceiling_m: float | None = None, propeller: PropellerModel = PropellerModel()) -> dict:
    """This flight's summary; with earlier boots in the file (fd.earlier) their results count too."""
    s = _summarize_one(fd, ceiling_m, propeller)
    if not fd.earlier:
        return s
    def row(k: int, one: dict) -> dict:
        return {"flight": k, "status": one["status"], "failures": one["failures"],
                "max_altitude_m": one.get("max_altitude_m"), "time_to_ceiling_s": one.get("time_to_ceiling_s")}

    flights = [row(k, _summarize_one(e, ceiling_m, propeller) if len(e) else {"status": "NO FLIGHT", "failures": []})
               for k, e in enumerate(fd.earlier, 1)]
    n = len(flights) + 1
    flights.append(row(n, s))
    s["flights"] = flights
    s["notes"] = [f"this file holds {n} boots of the vehicle (flights appended to one tlog); "
                  f"the figures and numbers are of the last one (flight {n})", *s.get("notes", [])]
    for f in flights[:-1]:
        if f["status"] == "FAILED":
            s["failures"].append(f"flight {f['flight']} of {n} in this file FAILED: {'; '.join(f['failures'])}")
        elif f["status"] == "DEGRADED" and s["status"] == "OK":
            s["status"] = "DEGRADED"
    if s["failures"]:
        s["status"] = "FAILED"
    s["ok"] = s["status"] == "OK"
    return s


def _summarize_one(fd: FlightData, ceiling_m: float | None, propeller: PropellerModel) -> dict:
    es, t = fd.es, fd.t_s
    if len(t) == 0:
        return {"ok": False, "status": "FAILED", "failures": ["no ENVELOPE_STATUS in the log"]}
    phase = es["phase"].astype(int)
    i_asc = _first(phase == mavlink.AIRSHIP_PHASE_ASCENT)
    t0 = t[i_asc] if i_asc is not None else t[0]
    alt = es["altitude_m"]
    notes = []
    if fd.other_systems:
        notes.append(f"the file holds other vehicles ({', '.join(f'sysid {k}' for k in fd.other_systems)}), "
                     f"ignored: this report is of sysid {fd.system}")
    # The mission's ceiling (given, or the one the vehicle took off for), never the highest altitude seen.
    ceiling = ceiling_m if ceiling_m else vehicle_ceiling_m(fd)
    tol = fd.params.get("HOLD_TOL_M", HOLD_TOL_DEFAULT_M)
    flying = t >= t0
    settled = t >= t0 + SETTLE_S
    early = flying & ~settled
    dp = es["dp_pa"]
    dt = np.diff(t, append=t[-1])

    def rng(mask, a):
        return (float(a[mask].min()), float(a[mask].max())) if mask.any() else (math.nan, math.nan)

    dp_set = rng(settled, dp)
    dp_early = rng(early, dp)
    out_set = settled & ((dp < TARGET_BAND[0]) | (dp > TARGET_BAND[1]))
    out_early = early & ((dp < SAFE_BAND[0]) | (dp > SAFE_BAND[1]))
    verr = es["climb_mps"] - es["climb_ref_mps"]
    asc = settled & (phase != mavlink.AIRSHIP_PHASE_HOLD)
    power = propeller.power_w(es["thrust_n"], es["climb_mps"], es["p_atm_pa"], es["t_atm_k"])
    d_he = es["t_he_k"] - es["t_atm_k"]
    d_air = es["t_air_k"] - es["t_atm_k"]
    supercool = flying & (es["t_air_k"] < es["t_he_k"]) & (es["t_he_k"] < es["t_atm_k"])
    superheat = flying & (es["t_he_k"] > es["t_atm_k"])
    frac_cool = float(supercool.sum() / max(flying.sum(), 1))
    frac_heat = float(superheat.sum() / max(flying.sum(), 1))
    thermal = "supercool" if frac_cool > 0.5 else "superheat" if frac_heat > 0.5 else "mixed"
    alarms = int(np.bitwise_or.reduce(es["alarms"].astype(int))) if len(t) else 0
    temps = {}
    for km in (1, 7, 11, 19):
        i = _first(flying & (alt >= km * 1000))
        temps[f"{km}km"] = None if i is None else {
            "t_air_k": float(es["t_air_k"][i]), "t_he_k": float(es["t_he_k"][i]), "t_atm_k": float(es["t_atm_k"][i])}
    # As the SITL's summary: from takeoff to the first arrival within HOLD_TOL_M of the ceiling (from below: a
    # sparse log or a telemetry gap may step over the band).
    i_reach = None if ceiling is None or i_asc is None else _first(flying & (alt >= ceiling - tol))
    ttc = float(t[i_reach] - t0) if i_reach is not None else None
    failures = []
    no_flight = i_asc is None
    if no_flight:
        failures.append(f"no flight in this log: the vehicle never started an ascent "
                        f"(phase {PHASE_NAMES.get(int(phase[-1]), str(phase[-1]))}, max altitude {alt.max():.0f} m)")
        thermal = "n/a (no flight)"
    elif ceiling is None:
        failures.append(f"ceiling unknown: the log does not hold the vehicle's takeoff ceiling (give --ceiling M); "
                        f"max altitude {alt.max():.0f} m")
    elif ttc is None:
        failures.append(f"ceiling {ceiling:g} m not reached (max altitude {alt.max():.0f} m)")
    if out_set.any() and not no_flight:
        failures.append(f"dP outside {TARGET_BAND[0]:g}-{TARGET_BAND[1]:g} Pa for {float(dt[out_set].sum()):.1f} s after the first 10 min")
    if out_early.any() and not no_flight:
        failures.append(f"dP outside {SAFE_BAND[0]:g}-{SAFE_BAND[1]:g} Pa for {float(dt[out_early].sum()):.1f} s in the first 10 min")
    # ENVELOPE_STATUS missing by timestamp; a long gap makes the flight DEGRADED, not OK.
    gaps = gaps_from_times(t)
    env_missing = sum(g.missing for g in gaps)
    long_gaps = [g for g in gaps if g.duration_s > GAP_DEGRADED_S]
    ballonet = _first(flying & ((es["alarms"].astype(int) & mavlink.AIRSHIP_ALARM_BALLONET_EMPTY) != 0))
    return {
        "ok": not failures and not long_gaps,
        "status": "NO FLIGHT" if no_flight else "FAILED" if failures else "DEGRADED" if long_gaps else "OK",
        "failures": failures,
        "notes": notes,
        "system": fd.system,
        "telemetry_gaps": [{**asdict(g), "duration_s": g.duration_s} for g in long_gaps],
        "samples": len(t),
        "ceiling_m": ceiling,
        "ceiling_tolerance_m": tol,
        "max_altitude_m": float(alt.max()),
        "time_to_ceiling_s": ttc,
        "time_to_ceiling_h": None if ttc is None else ttc / 3600,
        "ascent_start_s": float(t0),
        "dp_min_pa": dp_set[0], "dp_max_pa": dp_set[1],
        "dp_first10min_min_pa": dp_early[0], "dp_first10min_max_pa": dp_early[1],
        "dp_out_of_band_s": float(dt[out_set].sum()),
        "v_error_rms_mps": float(np.sqrt(np.mean(verr[asc] ** 2))) if asc.any() else math.nan,
        "v_error_max_mps": float(np.abs(verr[asc]).max()) if asc.any() else math.nan,
        "thrust_max_n": float(es["thrust_n"].max()),
        "power_max_w": float(power.max()),
        "energy_kwh": float(np.sum(power * dt) / 3.6e6),
        "air_exhausted_kg": float(es["m_air_kg"][flying][0] - es["m_air_kg"][flying].min()) if flying.any() else 0.0,
        "thermal_regime": thermal,
        "supercool_fraction": frac_cool,
        "superheat_fraction": frac_heat,
        "t_he_minus_atm_k": [float(d_he[flying].min()), float(d_he[flying].max())],
        "t_air_minus_atm_k": [float(d_air[flying].min()), float(d_air[flying].max())],
        "temperatures": temps,
        "alarms_seen": alarm_text(alarms),
        "ballonet_empty_at_m": None if ballonet is None else float(alt[ballonet]),
        "final_phase": PHASE_NAMES.get(int(phase[-1]), str(phase[-1])),
        "link": {"frames": fd.frames, "received": fd.seq.received, "lost": fd.seq.lost, "quality": fd.seq.quality,
                 "envelope_missing": env_missing, "envelope_gaps": len(gaps), "restarts": fd.seq.restarts,
                 "seq_frozen_senders": fd.seq.frozen_senders, "gap_degraded_s": GAP_DEGRADED_S,
                 "corrupt_bytes_skipped": fd.skipped_bytes},
        "power_model": {"model": "actuator disk, axial climb: P = T (v + v_i) / FM", **asdict(propeller)},
        "paper_claims": PAPER_CLAIMS,
    }


def json_safe(v):
    """``v`` with numpy scalars as Python numbers and non-finite floats as None."""
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [json_safe(x) for x in v]
    if isinstance(v, (bool, int, str)) or v is None:
        return v
    if isinstance(v, (np.bool_, np.integer)):
        return v.item()
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    return f if math.isfinite(f) else None


def to_json(obj) -> str:
    """Strict JSON (other tools refuse a bare NaN): non-finite numbers become null."""
    return json.dumps(json_safe(obj), indent=2, allow_nan=False)


def _fmt(v, fmt="{:.1f}"):
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v)


def _rows(s: dict) -> list[tuple[str, str, str]]:
    """(quantity, this flight's value, the paper's claim) for the summary table."""
    f = _fmt
    return [
        ("Time to ceiling", f(s.get("time_to_ceiling_h"), "{:.2f} h"), PAPER_CLAIMS["time_to_ceiling_h"]),
        ("dP after 10 min", f"{f(s['dp_min_pa'])}-{f(s['dp_max_pa'])} Pa (out of 340-420 for {f(s['dp_out_of_band_s'])} s)",
         PAPER_CLAIMS["dp_band"]),
        ("dP first 10 min", f"{f(s['dp_first10min_min_pa'])}-{f(s['dp_first10min_max_pa'])} Pa (safe 300-600)", ""),
        ("Peak thrust", f(s["thrust_max_n"], "{:.1f} N"), PAPER_CLAIMS["thrust"]),
        ("Peak power", f(s["power_max_w"], "{:.0f} W"), "Fig 14 (model not stated in the paper)"),
        ("Thermal regime", f"{s['thermal_regime']} (supercool {100 * s['supercool_fraction']:.0f} % of the flight, "
         f"T_He-T_atm {s['t_he_minus_atm_k'][0]:+.1f}..{s['t_he_minus_atm_k'][1]:+.1f} K)", PAPER_CLAIMS["thermal"]),
        ("Climb error after 10 min", f"rms {f(s['v_error_rms_mps'], '{:.3f}')} m/s, max {f(s['v_error_max_mps'], '{:.3f}')} m/s", ""),
        ("Air exhausted", f(s["air_exhausted_kg"], "{:.1f} kg"), "Fig 10 plots the air left in the ballonet"),
        ("Alarms", s["alarms_seen"].replace("|", "\\|"), ""),  # the names' separator would split the cell
        ("Link", f"{s['link']['received']} frames from the vehicle, {s['link']['lost']} lost by sequence gaps, "
                 f"{s['link']['envelope_missing']} ENVELOPE_STATUS missing by time", ""),
    ]


def _markdown(s: dict) -> str:
    out = ["# Flight report", "", f"Result: **{s['status']}**", ""]
    out += [f"- {x}" for x in s["failures"]]
    out += [f"- note: {x}" for x in s.get("notes", [])]
    out += [f"- telemetry gap {g['start_s']:.1f}-{g['end_s']:.1f} s ({g['duration_s']:.1f} s, {g['missing']} "
            f"ENVELOPE_STATUS missing)" for g in s["telemetry_gaps"]]
    if s["link"].get("corrupt_bytes_skipped"):
        out += [f"- the tlog holds {s['link']['corrupt_bytes_skipped']} corrupt bytes, skipped"]
    out += ["", "| quantity | this flight | paper |", "|---|---|---|"]
    out += [f"| {a} | {b} | {c} |" for a, b, c in _rows(s)]
    cmp = s.get("compare")
    if cmp is not None:
        c = cmp["summary"]
        out += ["", f"## Compared with {cmp['label']}", "",
                f"This flight is **{s['label']}** ({s['tlog']}), drawn solid; the compared flight is "
                f"**{cmp['label']}** ({cmp['tlog']}), drawn dashed on the same figures (fig16b: against altitude). "
                "The telemetry does not record which plant model flew; the names are the labels given to the "
                "report (--label, --compare-label; by default the file names).", "",
                f"| quantity | {s['label']} | {cmp['label']} |", "|---|---|---|",
                f"| Result | {s['status']} | {c['status']} |"]
        out += [f"| {a} | {b} | {b2} |" for (a, b, _), (_, b2, _) in zip(_rows(s), _rows(c))]
        out += [""] + [f"- {cmp['label']}: {x}" for x in c["failures"]]
    pm = s["power_model"]
    out += ["", f"Power model: {pm['model']}, {pm['n_rotors']} rotors of {pm['diameter_m']} m, FM {pm['figure_of_merit']}.", ""]
    out += [f"![{k}]({k}.png)" for k in s.get("figures", [])]
    return "\n".join(out) + "\n"


def flight_label(path: Path) -> str:
    """A flight's default name: a ``fly`` output's folder (DIR/flight.tlog), else the file's stem."""
    path = Path(path)
    return path.parent.name if path.name == "flight.tlog" and path.parent.name else path.stem


def read_flight(path: Path, option: str = "", *, system: int = 0) -> FlightData:
    """The flight in a tlog (of vehicle ``system``, 0 = the first heard), or ReportError naming ``option`` and
    the file (missing, unreadable, or no ENVELOPE_STATUS in it)."""
    where = f"{option} {path}".strip()
    try:
        fd = load_flight(path, system=system)
    except OSError as exc:
        raise ReportError(f"{where}: {exc.strerror or exc}") from None
    if not len(fd):
        raise ReportError(f"{where}: no ENVELOPE_STATUS in it (empty, or not a flight .tlog)")
    return fd


def write_report(tlog_path: Path, out: Path, *, ceiling_m: float | None = None,
                 propeller: PropellerModel = PropellerModel(), flight: FlightData | None = None,
                 label: str | None = None, compare: Path | None = None, compare_label: str | None = None) -> dict:
    """Figures, summary.md and summary.json of the flight in ``tlog_path`` (or ``flight``, already read) in
    ``out``; ``compare``: a second flight's tlog set beside it (ReportError if it holds no flight)."""
    out = Path(out)
    other = read_flight(compare, "--compare") if compare is not None else None  # refused before anything is written
    if out.exists() and not out.is_dir():
        raise ReportError(f"--out {out}: exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    fd = flight if flight is not None else load_flight(tlog_path)
    s = summarize(fd, ceiling_m=ceiling_m, propeller=propeller)
    s["label"] = label or flight_label(tlog_path)
    s["tlog"] = str(tlog_path)
    plotted = None
    if other is not None:
        c = summarize(other, ceiling_m=ceiling_m, propeller=propeller)
        c.pop("paper_claims", None)
        s["compare"] = {"label": compare_label or flight_label(compare), "tlog": str(compare), "summary": c}
        if s["compare"]["label"] == s["label"]:
            s["compare"]["label"] += " (compared)"
        from gcs.figures import PlottedFlight

        plotted = PlottedFlight(other, s["compare"]["label"], c["ascent_start_s"])
    written = {"summary.json"}
    if len(fd):
        from gcs.figures import plot_figures

        s["figures"] = [p.stem for p in plot_figures(fd, out, propeller, s["ascent_start_s"], label=s["label"],
                                                     compare=plotted)]
        (out / "summary.md").write_text(_markdown(s))
        written |= {f"{k}.png" for k in s["figures"]} | {"summary.md"}
    (out / "summary.json").write_text(to_json(s))
    _remove_stale(out, written)
    return s


def report_files() -> tuple[str, ...]:
    """Every file name a report may write in its folder (and so may remove when this run did not write it)."""
    from gcs.figures import FIGURE_NAMES

    return tuple(f"{k}.png" for k in FIGURE_NAMES) + ("summary.md", "summary.json")


def _remove_stale(out: Path, written: set[str]) -> None:
    """An earlier report's outputs this one did not write (fig16b after a --compare run): only the report's own names."""
    for name in report_files():
        p = out / name
        if name not in written and p.is_file() and not p.is_symlink():
            log.info("removing %s from an earlier report", p)
            p.unlink()
