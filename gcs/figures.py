"""The report's PNG figures: the paper's figures 6-16, a ΔP zoom, and the film, ballonet and buoyancy plots.

Every line breaks across missing telemetry (a NaN is put into each gap longer than
1.5 sample periods, as ``linkstats`` defines a gap), so a lost stretch shows as a hole,
never as a straight line. Y axes carry their quantity and unit; legends use plain names.
Derived quantities state their formula: ballonet volume V_bal = m_air R_air T_air / P_in
(ideal gas, eq 3), net buoyancy B = (rho_atm V - m_s - m_He - m_air) g with rho_atm =
P_atm / (R_air T_atm) (eq 5), from the vehicle's M_S_KG, M_HE_KG and HULL_VOL_M3
parameters when the tlog holds them.

With a compared flight (``airship-gcs report A.tlog --compare B.tlog``) every figure draws
B's lines on the same axes in the same colours, dashed (a line that is dashed for A is
dotted for B), and each legend entry names its flight; fig16b adds the temperature
differences against altitude, where two flights that climb at different rates line up.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from gcs.flightdata import FlightData
from gcs.power import PropellerModel
from gcs.report import SAFE_BAND, SETTLE_S, TARGET_BAND

R_AIR_JKGK = 287.0
G_MPS2 = 9.80665
ZOOM_S = 900.0
MAX_POINTS = 20000
COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def with_gaps(t: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    """(t, *ys) with a NaN row inserted after every sample followed by a gap (> 1.5 x the median step)."""
    if len(t) < 3:
        return (t, *ys)
    dt = np.diff(t)
    step = np.median(dt[dt > 0]) if (dt > 0).any() else 0.0
    cut = np.flatnonzero(dt > 1.5 * step) + 1 if step > 0 else np.array([], dtype=int)
    if cut.size == 0:
        return (t, *ys)
    t_out = np.insert(t.astype(float), cut, np.nan)
    return (t_out, *(np.insert(np.asarray(y, dtype=float), cut, np.nan) for y in ys))


class PlottedFlight(NamedTuple):
    """One flight of a report: its data, its name in the legends (None: no name) and its ascent start."""

    flight: FlightData
    label: str | None
    t_ascent_s: float


def _series(fd: FlightData, propeller: PropellerModel) -> dict[str, np.ndarray]:
    es = fd.es
    s = {
        "altitude": es["altitude_m"], "climb": es["climb_mps"], "climb_ref": es["climb_ref_mps"],
        "p_in": es["p_in_pa"], "p_atm": es["p_atm_pa"], "dp": es["dp_pa"], "dp_ref": es["dp_ref_pa"],
        "m_air": es["m_air_kg"], "m_air_rate": es["m_air_rate_kgps"], "valve": es["valve_opening"],
        "thrust": es["thrust_n"],
        "power": propeller.power_w(es["thrust_n"], es["climb_mps"], es["p_atm_pa"], es["t_atm_k"]),
        "t_air": es["t_air_k"], "t_he": es["t_he_k"], "t_atm": es["t_atm_k"],
        "film_min": es["film_t_min_k"], "film_mean": es["film_t_mean_k"], "film_max": es["film_t_max_k"],
        "v_bal": es["m_air_kg"] * R_AIR_JKGK * es["t_air_k"] / es["p_in_pa"],
    }
    p = fd.params
    if all(k in p for k in ("M_S_KG", "M_HE_KG", "HULL_VOL_M3")):
        rho = es["p_atm_pa"] / (R_AIR_JKGK * es["t_atm_k"])
        s["buoyancy"] = (rho * p["HULL_VOL_M3"] - p["M_S_KG"] - p["M_HE_KG"] - es["m_air_kg"]) * G_MPS2
    return s


def _decimated(pf: PlottedFlight, propeller: PropellerModel) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(time h, series) at most ~MAX_POINTS a line: a 10 Hz, 8 h flight has ~300k samples."""
    step = max(1, len(pf.flight) // MAX_POINTS)
    full = _series(pf.flight, propeller)
    return pf.flight.t_s[::step] / 3600, {k: v[::step] for k, v in full.items()}


#: Every figure plot_figures may write (NAME.png): the report removes an earlier run's that this one did not write.
FIGURE_NAMES = ("fig06", "fig07", "fig08", "fig09", "fig09b", "fig10", "fig11", "fig12", "fig13", "fig14", "fig15",
                "fig16", "fig16b", "fig17", "fig18", "fig19")


def plot_figures(fd: FlightData, out: Path, propeller: PropellerModel, t_ascent_s: float, *,
                 label: str | None = None, compare: PlottedFlight | None = None) -> list[Path]:
    """Write the PNGs into ``out``; return their paths in report order. ``compare``: a second flight drawn
    dashed on the same axes (then ``label`` names this one in the legends)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    main = PlottedFlight(fd, label, t_ascent_s)
    flights = [main] + ([compare] if compare is not None else [])
    decimated = [_decimated(pf, propeller) for pf in flights]
    h = decimated[0][0]
    settle_h = (t_ascent_s + SETTLE_S) / 3600
    paths: list[Path] = []

    def named(name, i):
        """Legend text of a line of flight i: the line's name, and the flight's when there are two."""
        who = flights[i].label if compare is not None else None
        if name and who:
            return f"{name} ({who})"
        return name or who

    def line(ax, x, y, label=None, **kw):
        xg, yg = with_gaps(x * 3600, y)
        ax.plot(xg / 3600, yg, lw=1.0, label=label, **kw)

    def lines_of_all(ax, make, specs):
        """For each flight i draw ``make(series_i)`` for each (key-or-fn, name, kw) of specs."""
        for i, (hi, si) in enumerate(decimated):
            for j, (y, name, kw) in enumerate(specs):
                kw = {"color": COLOURS[j % len(COLOURS)], **kw}
                if i:
                    kw["ls"] = ":" if kw.get("ls") in ("--", "dashed") else "--"
                line(ax, hi, make(si, y), named(name, i), **kw)

    def save(fig, name, axes, xlabel="simulated time (h)"):
        for ax in axes:
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8, loc="best")
        axes[-1].set_xlabel(xlabel)
        fig.tight_layout()
        assert name in FIGURE_NAMES, name  # else an earlier report's copy would never be cleaned up
        p = out / f"{name}.png"
        fig.savefig(p)
        plt.close(fig)
        paths.append(p)

    def single(name, title, ylabel, specs):
        """specs: (series key or function of the series, name in the legend, plot keywords)."""
        fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
        lines_of_all(ax, lambda si, y: si[y] if isinstance(y, str) else y(si), specs)
        ax.set_title(title)
        ax.set_ylabel(ylabel)
        save(fig, name, [ax])

    def bands(ax, t0_h, t1_h):
        ax.fill_between([t0_h, settle_h], *SAFE_BAND, color="grey", alpha=0.12, label="safe band 300-600 Pa (first 10 min)")
        ax.fill_between([settle_h, t1_h], *TARGET_BAND, color="orange", alpha=0.15,
                        label="target band 340-420 Pa (after 10 min)")

    single("fig06", "Fig 6 - altitude", "altitude (m)", [("altitude", None, {})])
    single("fig07", "Fig 7 - climb rate and its reference", "climb rate (m/s)",
           [("climb", "climb rate", {}), ("climb_ref", "reference", {"ls": "--", "color": "red"})])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), dpi=100, sharex=True, height_ratios=[2, 1])
    lines_of_all(a1, lambda si, k: si[k] / 1000, [("p_in", "P_in (envelope)", {"color": "tab:red"}),
                                                  ("p_atm", "P_atm (outside)", {"color": "tab:blue", "ls": "--"})])
    a1.set_ylabel("pressure (kPa)")
    a1.set_title("Fig 8 - envelope and atmospheric pressure")
    lines_of_all(a2, lambda si, _: si["p_in"] - si["p_atm"], [(None, "P_in - P_atm", {"color": "tab:purple"})])
    a2.set_ylabel("difference (Pa)")
    save(fig, "fig08", [a1, a2])
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    bands(ax, h[0], max(hi[-1] for hi, _ in decimated))
    lines_of_all(ax, lambda si, k: si[k], [("dp", "dP", {"color": "tab:purple"}),
                                           ("dp_ref", "reference", {"color": "red", "ls": "--"})])
    ax.set_title("Fig 9 - pressure difference dP = P_in - P_atm")
    ax.set_ylabel("dP (Pa)")
    save(fig, "fig09", [ax])
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    ax.fill_between([0, SETTLE_S / 60], *SAFE_BAND, color="grey", alpha=0.12, label="safe band 300-600 Pa (first 10 min)")
    ax.fill_between([SETTLE_S / 60, ZOOM_S / 60], *TARGET_BAND, color="orange", alpha=0.15,
                    label="target band 340-420 Pa (after 10 min)")
    for i, pf in enumerate(flights):  # each flight from its own ascent start
        t_full, es = pf.flight.t_s, pf.flight.es
        zoom = (t_full >= pf.t_ascent_s - 60) & (t_full <= pf.t_ascent_s + ZOOM_S)
        xg, dpg, refg = with_gaps((t_full[zoom] - pf.t_ascent_s), es["dp_pa"][zoom], es["dp_ref_pa"][zoom])
        ax.plot(xg / 60, dpg, lw=1.0, color="tab:purple", ls="--" if i else "-", label=named("dP", i))
        ax.plot(xg / 60, refg, lw=1.0, color="red", ls=":" if i else "--", label=named("reference", i))
    ax.set_title("Fig 9b - dP in the first 15 minutes of the ascent")
    ax.set_ylabel("dP (Pa)")
    save(fig, "fig09b", [ax], xlabel="minutes since the ascent started")
    exhausted = [float(si["m_air"][0] - np.nanmin(si["m_air"])) if len(si["m_air"]) else 0.0 for _, si in decimated]
    said = ", ".join(f"{x:.0f} kg" + (f" ({flights[i].label})" if compare is not None and flights[i].label else "")
                     for i, x in enumerate(exhausted))
    single("fig10", f"Fig 10 - air left in the ballonet (air exhausted: {said})", "ballonet air mass (kg)",
           [("m_air", None, {})])
    single("fig11", "Fig 11 - ballonet air mass rate (negative: exhausted)", "air mass rate (kg/s)",
           [("m_air_rate", None, {})])
    single("fig12", "Fig 12 - exhaust valve opening", "valve opening (0 closed .. 1 open)", [("valve", None, {})])
    single("fig13", "Fig 13 - vertical thrust", "thrust (N)", [("thrust", None, {})])
    single("fig14", "Fig 14 - actuator power (actuator-disk model)", "power (W)", [("power", None, {})])
    single("fig15", "Fig 15 - gas and air temperatures", "temperature (K)",
           [("t_air", "ballonet air", {}), ("t_he", "helium", {}), ("t_atm", "atmosphere", {"ls": "--"})])
    differences = [(lambda si: si["t_air"] - si["t_atm"], "air - atmosphere", {}),
                   (lambda si: si["t_he"] - si["t_atm"], "helium - atmosphere", {}),
                   (lambda si: si["t_air"] - si["t_he"], "air - helium", {})]
    single("fig16", "Fig 16 - temperature differences", "difference (K)", differences)
    if compare is not None:
        fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
        for i, (_, si) in enumerate(decimated):
            for j, (fn, name, _) in enumerate(differences):
                ax.plot(fn(si), si["altitude"] / 1000, lw=1.0, color=COLOURS[j], ls="--" if i else "-",
                        label=named(name, i))
        ax.axvline(0.0, color="grey", lw=0.8)
        ax.set_title("Fig 16b - temperature differences against altitude")
        ax.set_ylabel("altitude (km)")
        save(fig, "fig16b", [ax], xlabel="difference (K); below 0: colder")
    single("fig17", "Film temperatures (hull membrane)", "temperature (K)",
           [("film_max", "film max", {}), ("film_mean", "film mean", {}), ("film_min", "film min", {}),
            ("t_atm", "atmosphere", {"ls": "--", "color": "grey"})])
    single("fig18", "Ballonet volume (V = m_air R_air T_air / P_in)", "ballonet volume (m³)", [("v_bal", None, {})])
    if all("buoyancy" in si for _, si in decimated):
        single("fig19", "Net buoyancy B = (rho_atm V - m_s - m_He - m_air) g", "net buoyancy (N)",
               [("buoyancy", None, {})])
    return paths
