"""Solar position vs NREL SPA (pvlib) and eq 16-19 fluxes."""
import math
import warnings
from datetime import datetime, timedelta, timezone

import numpy as np
import pandas as pd
import pytest

from plant import sun

pvlib = pytest.importorskip("pvlib")


def _vec(el, az):
    el, az = np.radians(el), np.radians(az)
    return np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)], axis=-1)


def test_solar_position_matches_spa_many_sites_and_times():
    """Elevation and sun direction within 0.05 deg of NREL SPA (geometric, no refraction)."""
    rng = np.random.default_rng(2)
    n = 400
    base = datetime(2000, 1, 1, tzinfo=timezone.utc)
    times = [base + timedelta(seconds=float(s)) for s in rng.uniform(0, 50 * 365.25 * 86400, n)]
    lats, lons = rng.uniform(-85, 85, n), rng.uniform(-180, 180, n)
    el_err, sep = [], []
    for t, la, lo in zip(times, lats, lons):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = pvlib.solarposition.spa_python(pd.DatetimeIndex([t]), la, lo, delta_t=69.0)
        mine = sun.solar_position_at(t, la, lo, delta_t_s=69.0)
        el_err.append(abs(mine.elevation_deg - ref["elevation"].iloc[0]))
        c = float(_vec(mine.elevation_deg, mine.azimuth_deg) @ _vec(ref["elevation"].iloc[0], ref["azimuth"].iloc[0]))
        sep.append(math.degrees(math.acos(min(1.0, c))))
    assert max(el_err) < 0.05
    assert max(sep) < 0.05


def test_xiamen_launch_geometry():
    """Default launch (Xiamen, 08:00 +08:00 on 2026-09-23) has the sun low in the east."""
    t = datetime.fromisoformat("2026-09-23T08:00:00+08:00")
    pos = sun.solar_position_at(t, 24.446111, 118.067778)
    assert 20.0 < pos.elevation_deg < 35.0
    assert 80.0 < pos.azimuth_deg < 110.0
    noon = sun.solar_position_at(datetime.fromisoformat("2026-09-23T11:50:00+08:00"), 24.446111, 118.067778)
    assert noon.elevation_deg == pytest.approx(90.0 - 24.446 + noon.declination_deg, abs=0.5)


def test_fluxes_eq16_19():
    """Eq 16-19 with e = 0.01671; zero at night; p_t^m -> 1 at very low pressure."""
    params = sun.SolarFluxParams()
    assert params.eccentricity == 0.01671
    assert sun.solar_fluxes(-1.0, 101325.0, 266).total_wm2 == 0.0
    f = sun.solar_fluxes(60.0, 101325.0, 266)
    assert f.total_wm2 == pytest.approx(f.direct_wm2 + f.diffuse_wm2 + f.reflected_wm2)  # eq 19
    assert f.reflected_wm2 == pytest.approx(params.albedo * (f.direct_wm2 * math.sin(math.radians(60)) + f.diffuse_wm2))
    top = sun.solar_fluxes(60.0, 1e-6, 266)
    e = params.eccentricity
    assert top.direct_wm2 < 1367.0 * ((1 + e) / (1 - e * e)) ** 2
    assert top.direct_wm2 > 1300.0 and top.diffuse_wm2 < 1e-3
    high, low = sun.solar_fluxes(40.0, 5475.0, 266), sun.solar_fluxes(40.0, 101325.0, 266)
    assert high.direct_wm2 > low.direct_wm2


def test_perihelion_brighter_than_aphelion():
    """Eq 16 distance factor: January (n~3) brighter than July (n~185)."""
    jan = sun.solar_fluxes(50.0, 1e-3, 3).direct_wm2
    jul = sun.solar_fluxes(50.0, 1e-3, 185).direct_wm2
    assert jan / jul == pytest.approx(((1 + 0.01671) / (1 - 0.01671)) ** 2, rel=0.01)


def test_spa_paper_example():
    """Published NREL SPA example (Reda & Andreas 2004, Table A4.1): 2003-10-17 12:30:30 -07:00,
    39.742476 N 105.1786 W: azimuth 194.34024 deg, zenith 50.11162 deg with refraction, i.e.
    50.12795 deg geometric."""
    t = datetime.fromisoformat("2003-10-17T12:30:30-07:00")
    pos = sun.solar_position_at(t, 39.742476, -105.1786, delta_t_s=67.0)
    assert pos.azimuth_deg == pytest.approx(194.34024, abs=0.05)
    assert 90.0 - pos.elevation_deg == pytest.approx(50.12795, abs=0.05)
