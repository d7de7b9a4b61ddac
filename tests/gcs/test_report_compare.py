"""``airship-gcs report A.tlog --compare B.tlog``: two flights on the same figures, and bad compare files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure

from gcs.cli import main
from gcs.report import flight_label
from gcs.tlog import TlogWriter
from mavlink_dialect import mavlink
from tlog_kit import TlogClock

N = 900  # 1 Hz: 15 min of flight


def _flight(path: Path, gas_minus_atm_k: float, air_minus_he_k: float) -> dict[str, np.ndarray]:
    """A short ascent whose helium is ``gas_minus_atm_k`` off the atmosphere; returns its columns."""
    t = np.arange(N, dtype=float)
    alt = 0.5 * t
    t_atm = 288.15 - 0.0065 * alt
    cols = {"t_he_k": t_atm + gas_minus_atm_k, "t_air_k": t_atm + gas_minus_atm_k + air_minus_he_k, "t_atm_k": t_atm,
            "altitude_m": alt, "dp_pa": 352.0 + 3.0 * np.sin(t / 60)}
    mav = mavlink.MAVLink(None, 1, 1)
    w = TlogWriter(path, TlogClock())
    for i in range(N):
        w.record(mavlink.MAVLink_envelope_status_message(
            int(t[i] * 1000), cols["dp_pa"][i], 352.0, 1e5, 1e5 - 352, cols["t_air_k"][i], cols["t_he_k"][i], t_atm[i],
            280.0, 290.0, 300.0, 800.0 - 0.01 * i, -0.01, 0.1, 200.0, 0.5, 0.5, alt[i], 0,
            mavlink.AIRSHIP_PHASE_ASCENT if i < N - 60 else mavlink.AIRSHIP_PHASE_HOLD).pack(mav))
    w.close()
    return cols


@pytest.fixture
def drawn(monkeypatch):
    """Every saved figure's lines: {png stem: {legend label: (x, y, linestyle)}}."""
    figs: dict[str, dict[str, tuple]] = {}
    real = Figure.savefig

    def savefig(self, fname, *a, **k):
        figs[Path(fname).stem] = {ln.get_label(): (np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float),
                                                   ln.get_linestyle()) for ax in self.axes for ln in ax.get_lines()}
        return real(self, fname, *a, **k)

    monkeypatch.setattr(Figure, "savefig", savefig)
    return figs


def _finite(a):
    return a[np.isfinite(a)]


def test_compare_draws_both_flights_dashed_on_the_same_axes(tmp_path, drawn, capsys):
    good = _flight(tmp_path / "good.tlog", +20.0, -5.0)  # superheat, as the corrected model flies
    cold = _flight(tmp_path / "cold.tlog", -10.0, -4.0)  # supercool: T_air < T_He < T_atm
    out = tmp_path / "rep"
    assert main(["report", str(tmp_path / "good.tlog"), "--out", str(out), "--label", "corrected",
                 "--compare", str(tmp_path / "cold.tlog"), "--compare-label", "as printed"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["thermal_regime"] == "superheat" and printed["compare"]["thermal_regime"] == "supercool"

    fig15 = drawn["fig15"]
    for name, key in (("helium", "t_he_k"), ("ballonet air", "t_air_k"), ("atmosphere", "t_atm_k")):
        _, y_main, ls_main = fig15[f"{name} (corrected)"]
        _, y_cmp, ls_cmp = fig15[f"{name} (as printed)"]
        assert np.allclose(_finite(y_main), good[key]) and np.allclose(_finite(y_cmp), cold[key])
        assert ls_cmp != ls_main
    assert fig15["helium (as printed)"][2] == "--" and fig15["atmosphere (as printed)"][2] == ":"
    x16b, y16b, _ = drawn["fig16b"]["helium - atmosphere (as printed)"]
    assert np.allclose(x16b, -10.0) and np.allclose(y16b, cold["altitude_m"] / 1000)  # against altitude
    assert np.allclose(drawn["fig16b"]["air - helium (corrected)"][0], -5.0)
    assert np.allclose(_finite(drawn["fig09"]["dP (as printed)"][1]), cold["dp_pa"])
    assert np.allclose(_finite(drawn["fig06"]["as printed"][1]), cold["altitude_m"])  # unnamed line: the flight's name
    for fig in ("fig07", "fig08", "fig10", "fig13", "fig16", "fig17", "fig18"):
        for who in ("corrected", "as printed"):
            assert any(k == who or k.endswith(f"({who})") for k in drawn[fig]), (fig, who)

    md = (out / "summary.md").read_text()
    assert "| quantity | corrected | as printed |" in md and "does not record which plant model flew" in md
    compared = md[md.index("## Compared with as printed"):]
    row = next(line for line in compared.splitlines() if line.startswith("| Thermal regime")).split("|")
    assert row[2].strip().startswith("superheat") and row[3].strip().startswith("supercool (supercool 100 %")
    j = json.loads((out / "summary.json").read_text())
    assert j["label"] == "corrected" and j["compare"]["label"] == "as printed"
    assert j["compare"]["summary"]["supercool_fraction"] > 0.9 and "fig16b" in j["figures"]


def test_without_compare_the_report_is_one_flight(tmp_path, drawn):
    _flight(tmp_path / "a.tlog", 5.0, -1.0)
    assert main(["report", str(tmp_path / "a.tlog"), "--out", str(tmp_path / "rep")]) == 0
    assert "fig16b" not in drawn and set(drawn["fig15"]) == {"ballonet air", "helium", "atmosphere"}
    assert "Compared with" not in (tmp_path / "rep" / "summary.md").read_text()


def test_default_labels_name_the_fly_folder_or_the_file():
    assert flight_label(Path("flights/as_printed/flight.tlog")) == "as_printed"
    assert flight_label(Path("x/morning.tlog")) == "morning"


def test_a_bad_compare_file_is_a_one_line_error(tmp_path, capsys):
    _flight(tmp_path / "a.tlog", 5.0, -1.0)
    (tmp_path / "empty.tlog").write_bytes(b"")
    (tmp_path / "junk.tlog").write_bytes(bytes(range(256)) * 40)
    hb = tmp_path / "heartbeats.tlog"  # a valid tlog without a flight in it
    w, mav = TlogWriter(hb, TlogClock()), mavlink.MAVLink(None, 1, 1)
    for i in range(5):
        w.record(mavlink.MAVLink_heartbeat_message(1, 2, 3, i, 4, 3).pack(mav))
    w.close()
    (tmp_path / "folder.tlog").mkdir()
    for bad in ("missing.tlog", "empty.tlog", "junk.tlog", "heartbeats.tlog", "folder.tlog"):
        out = tmp_path / f"rep-{bad}"
        assert main(["report", str(tmp_path / "a.tlog"), "--out", str(out), "--compare", str(tmp_path / bad)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"airship-gcs report: --compare {tmp_path / bad}:") and err.count("\n") == 1, err
        assert not out.exists()  # refused before anything is written
        assert main(["report", str(tmp_path / bad), "--out", str(out)]) == 2  # the same for the flight itself
        err = capsys.readouterr().err
        assert err.startswith(f"airship-gcs report: {tmp_path / bad}:") and err.count("\n") == 1, err
        assert not out.exists()
    assert main(["report", str(tmp_path / "a.tlog"), "--out", str(tmp_path / "r"), "--compare-label", "x"]) == 2
    assert "--compare-label needs --compare" in capsys.readouterr().err
