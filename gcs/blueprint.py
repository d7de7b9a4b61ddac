"""Default Rerun blueprint: the views of the paper's figures 6-16, plus the hull and events.

Entity paths are defined here once (``PATHS``) and used by the logger, the
report and the tests, so the layout and the data cannot drift apart.
"""

from __future__ import annotations

from types import MappingProxyType

import rerun as rr
import rerun.blueprint as rrb

TIMELINE = "sim_time"

# ENVELOPE_STATUS field -> entity path (reads as the physics).
ENVELOPE_PATHS = MappingProxyType({
    "altitude_m": "/flight/altitude",
    "climb_mps": "/flight/climb",
    "climb_ref_mps": "/flight/climb_ref",
    "dp_pa": "/envelope/dp",
    "dp_ref_pa": "/envelope/dp_ref",
    "p_in_pa": "/envelope/p_in",
    "p_atm_pa": "/envelope/p_atm",
    "m_air_kg": "/envelope/air_mass",
    "m_air_rate_kgps": "/envelope/air_mass_rate",
    "valve_opening": "/actuators/valve",
    "thrust_n": "/actuators/thrust",
    "t_air_k": "/thermal/t_air",
    "t_he_k": "/thermal/t_he",
    "t_atm_k": "/thermal/t_atm",
    "film_t_min_k": "/thermal/film_t_min",
    "film_t_mean_k": "/thermal/film_t_mean",
    "film_t_max_k": "/thermal/film_t_max",
    "phase": "/status/phase",
    "alarms": "/status/alarms",
})
# Derived series: path -> description (computed by the logger).
DERIVED_PATHS = MappingProxyType({
    "/flight/climb_error": "climb - climb_ref (m/s)",
    "/envelope/dp_error": "dp - dp_ref (Pa)",
    "/actuators/power": "actuator power (W), gcs.power.PropellerModel",
    "/thermal/diff/air_minus_atm": "T_air - T_atm (K)",
    "/thermal/diff/he_minus_atm": "T_He - T_atm (K)",
    "/thermal/diff/air_minus_he": "T_air - T_He (K)",
})
# Constant band lines for figure 9: safe band before 10 min, target band after.
BAND_PATHS = MappingProxyType({
    "/envelope/band/safe_min": 300.0,
    "/envelope/band/safe_max": 600.0,
    "/envelope/band/target_min": 340.0,
    "/envelope/band/target_max": 420.0,
})
HULL_PATH = "/hull/mesh"
FILM_MAP_PATH = "/hull/film_map_k"
EVENTS_PATH = "/events"
LINK_PATHS = ("/link/quality", "/link/lost")

# (title, entity paths) per paper figure, in paper order.
FIGURES: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("fig06", "Fig 6 - altitude (m)", ("/flight/altitude",)),
    ("fig07", "Fig 7 - climb rate vs reference (m/s)", ("/flight/climb", "/flight/climb_ref")),
    ("fig08", "Fig 8 - P_in and P_atm (Pa)", ("/envelope/p_in", "/envelope/p_atm")),
    ("fig09", "Fig 9 - dP vs reference, safe band (Pa)", ("/envelope/dp", "/envelope/dp_ref", *BAND_PATHS)),
    ("fig10", "Fig 10 - ballonet air mass (kg)", ("/envelope/air_mass",)),
    ("fig11", "Fig 11 - air mass rate / exhaust (kg/s)", ("/envelope/air_mass_rate",)),
    ("fig12", "Fig 12 - exhaust valve opening (0..1)", ("/actuators/valve",)),
    ("fig13", "Fig 13 - vertical thrust (N)", ("/actuators/thrust",)),
    ("fig14", "Fig 14 - actuator power (W)", ("/actuators/power",)),
    ("fig15", "Fig 15 - T_air, T_He, T_atm (K)", ("/thermal/t_air", "/thermal/t_he", "/thermal/t_atm")),
    (
        "fig16",
        "Fig 16 - temperature differences (K)",
        ("/thermal/diff/air_minus_atm", "/thermal/diff/he_minus_atm", "/thermal/diff/air_minus_he"),
    ),
)


#: Every plot shows the whole flight (not a window around the time cursor).
WHOLE_FLIGHT = rr.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())


def _ts(title: str, paths) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(
        name=title, origin="/", contents=list(paths),
        time_ranges=rrb.VisibleTimeRange(TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                         end=rrb.TimeRangeBoundary.infinite()),
        axis_x=rrb.archetypes.TimeAxis(view_range=WHOLE_FLIGHT),
    )


def default_blueprint() -> rrb.Blueprint:
    views = {key: _ts(title, paths) for key, title, paths in FIGURES}
    flight = rrb.Vertical(views["fig06"], views["fig07"], name="Flight")
    pressure = rrb.Vertical(views["fig08"], views["fig09"], name="Pressure")
    mass = rrb.Vertical(views["fig10"], views["fig11"], views["fig12"], name="Air mass & valve")
    thrust = rrb.Vertical(views["fig13"], views["fig14"], name="Thrust & power")
    thermal = rrb.Vertical(views["fig15"], views["fig16"], name="Temperatures")
    side = rrb.Vertical(
        rrb.Spatial3DView(name="Hull film temperature", origin="/hull", contents=[HULL_PATH]),
        rrb.Spatial2DView(name="Film temperature map (K; rows nose to tail)", origin=FILM_MAP_PATH),
        rrb.TextLogView(name="Events", origin=EVENTS_PATH),
        _ts("Link quality", LINK_PATHS),
        row_shares=[3, 1, 1, 1],
    )
    main = rrb.Tabs(flight, pressure, mass, thrust, thermal, name="Paper figures 6-16")
    return rrb.Blueprint(
        rrb.Horizontal(main, side, column_shares=[3, 2]),
        rrb.TimePanel(state="collapsed"),
        collapse_panels=False,
    )
