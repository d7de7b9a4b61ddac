"""The report's PNG figures: the paper's figures 6-16, a ΔP zoom, and the film, ballonet and buoyancy plots.

Every line breaks across missing telemetry (a NaN is put into each gap longer than
1.5 sample periods, as ``linkstats`` defines a gap), so a lost stretch shows as a hole,
never as a straight line. Y axes carry their quantity and unit; legends use plain names.
Derived quantities state their formula: ballonet volume V_bal = m_air R_air T_air / P_in
(ideal gas, eq 3), net buoyancy B = (rho_atm V - m_s - m_He - m_air) g with rho_atm =
P_atm / (R_air T_atm) (eq 5), from the vehicle's M_S_KG, M_HE_KG and HULL_VOL_M3
parameters when the tlog holds them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gcs.flightdata import FlightData
from gcs.power import PropellerModel
from gcs.report import SAFE_BAND, SETTLE_S, TARGET_BAND

R_AIR_JKGK = 287.0
G_MPS2 = 9.80665
ZOOM_S = 900.0
MAX_POINTS = 20000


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


def plot_figures(fd: FlightData, out: Path, propeller: PropellerModel, t_ascent_s: float) -> list[Path]:
    """Write the PNGs into ``out``; return their paths in report order."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    step = max(1, len(fd) // MAX_POINTS)  # ~20k points a line: a 10 Hz, 8 h flight has ~300k samples
    full = _series(fd, propeller)
    t_full = fd.t_s
    t = t_full[::step]
    s = {k: v[::step] for k, v in full.items()}
    h = t / 3600
    settle_h = (t_ascent_s + SETTLE_S) / 3600
    paths: list[Path] = []

    def line(ax, x, y, label=None, **kw):
        xg, yg = with_gaps(x * 3600, y)
        ax.plot(xg / 3600, yg, lw=1.0, label=label, **kw)

    def save(fig, name, axes, xlabel="simulated time (h)"):
        for ax in axes:
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8, loc="best")
        axes[-1].set_xlabel(xlabel)
        fig.tight_layout()
        p = out / f"{name}.png"
        fig.savefig(p)
        plt.close(fig)
        paths.append(p)

    def single(name, title, ylabel, lines):
        fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
        for y, label, kw in lines:
            line(ax, h, y, label, **kw)
        ax.set_title(title)
        ax.set_ylabel(ylabel)
        save(fig, name, [ax])

    def bands(ax, t0_h, t1_h):
        ax.fill_between([t0_h, settle_h], *SAFE_BAND, color="grey", alpha=0.12, label="safe band 300-600 Pa (first 10 min)")
        ax.fill_between([settle_h, t1_h], *TARGET_BAND, color="orange", alpha=0.15,
                        label="target band 340-420 Pa (after 10 min)")

    single("fig06", "Fig 6 - altitude", "altitude (m)", [(s["altitude"], None, {})])
    single("fig07", "Fig 7 - climb rate and its reference", "climb rate (m/s)",
           [(s["climb"], "climb rate", {}), (s["climb_ref"], "reference", {"ls": "--", "color": "red"})])
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6), dpi=100, sharex=True, height_ratios=[2, 1])
    line(a1, h, s["p_in"] / 1000, "P_in (envelope)", color="tab:red")
    line(a1, h, s["p_atm"] / 1000, "P_atm (outside)", color="tab:blue", ls="--")
    a1.set_ylabel("pressure (kPa)")
    a1.set_title("Fig 8 - envelope and atmospheric pressure")
    line(a2, h, s["p_in"] - s["p_atm"], "P_in - P_atm", color="tab:purple")
    a2.set_ylabel("difference (Pa)")
    save(fig, "fig08", [a1, a2])
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    bands(ax, h[0], h[-1])
    line(ax, h, s["dp"], "dP", color="tab:purple")
    line(ax, h, s["dp_ref"], "reference", color="red", ls="--")
    ax.set_title("Fig 9 - pressure difference dP = P_in - P_atm")
    ax.set_ylabel("dP (Pa)")
    save(fig, "fig09", [ax])
    zoom = (t_full >= t_ascent_s - 60) & (t_full <= t_ascent_s + ZOOM_S)
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    zm = (t_full[zoom] - t_ascent_s) / 60
    xg, dpg, refg = with_gaps(zm * 60, full["dp"][zoom], full["dp_ref"][zoom])
    ax.fill_between([0, SETTLE_S / 60], *SAFE_BAND, color="grey", alpha=0.12, label="safe band 300-600 Pa (first 10 min)")
    ax.fill_between([SETTLE_S / 60, ZOOM_S / 60], *TARGET_BAND, color="orange", alpha=0.15,
                    label="target band 340-420 Pa (after 10 min)")
    ax.plot(xg / 60, dpg, lw=1.0, color="tab:purple", label="dP")
    ax.plot(xg / 60, refg, lw=1.0, color="red", ls="--", label="reference")
    ax.set_title("Fig 9b - dP in the first 15 minutes of the ascent")
    ax.set_ylabel("dP (Pa)")
    save(fig, "fig09b", [ax], xlabel="minutes since the ascent started")
    exhausted = float(s["m_air"][0] - np.nanmin(s["m_air"])) if len(s["m_air"]) else 0.0
    single("fig10", f"Fig 10 - air left in the ballonet (air exhausted: {exhausted:.0f} kg)", "ballonet air mass (kg)",
           [(s["m_air"], None, {})])
    single("fig11", "Fig 11 - ballonet air mass rate (negative: exhausted)", "air mass rate (kg/s)",
           [(s["m_air_rate"], None, {})])
    single("fig12", "Fig 12 - exhaust valve opening", "valve opening (0 closed .. 1 open)", [(s["valve"], None, {})])
    single("fig13", "Fig 13 - vertical thrust", "thrust (N)", [(s["thrust"], None, {})])
    single("fig14", "Fig 14 - actuator power (actuator-disk model)", "power (W)", [(s["power"], None, {})])
    single("fig15", "Fig 15 - gas and air temperatures", "temperature (K)",
           [(s["t_air"], "ballonet air", {}), (s["t_he"], "helium", {}), (s["t_atm"], "atmosphere", {"ls": "--"})])
    single("fig16", "Fig 16 - temperature differences", "difference (K)",
           [(s["t_air"] - s["t_atm"], "air - atmosphere", {}), (s["t_he"] - s["t_atm"], "helium - atmosphere", {}),
            (s["t_air"] - s["t_he"], "air - helium", {})])
    single("fig17", "Film temperatures (hull membrane)", "temperature (K)",
           [(s["film_max"], "film max", {}), (s["film_mean"], "film mean", {}), (s["film_min"], "film min", {}),
            (s["t_atm"], "atmosphere", {"ls": "--", "color": "grey"})])
    single("fig18", "Ballonet volume (V = m_air R_air T_air / P_in)", "ballonet volume (m³)", [(s["v_bal"], None, {})])
    if "buoyancy" in s:
        single("fig19", "Net buoyancy B = (rho_atm V - m_s - m_He - m_air) g", "net buoyancy (N)",
               [(s["buoyancy"], None, {})])
    return paths
