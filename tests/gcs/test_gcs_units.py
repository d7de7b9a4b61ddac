"""Ascent profiles -> mission items, hull mesh and map orientation, power model, tlog flushing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gcs import hull, trajectory
from gcs.power import PropellerModel
from gcs.tlog import TlogWriter, read_tlog
from mavlink_dialect import mavlink
from tlog_kit import TlogClock


def test_paper_profile_and_mission_items():
    p = trajectory.load_profile("paper")
    assert p.segments == (trajectory.Segment(7000, 0.5), trajectory.Segment(20000, 1.0))
    items = trajectory.to_mission(p)
    assert [i.command for i in items] == [mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_NAV_WAYPOINT] * 2
    assert items[0].param1 == 2 and items[0].param2 == 0.5  # speed type 2 = climb
    assert items[1].frame == mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT and items[1].z == 7000
    assert trajectory.from_mission(items).segments == p.segments
    assert "paper" in trajectory.builtin_names()


def test_profile_files(tmp_path):
    (tmp_path / "a.csv").write_text("# tops and speeds\ntop_altitude_m,climb_mps\n5000,0.4\n20000,0.9\n")
    assert trajectory.load_profile(tmp_path / "a.csv").ceiling_m == 20000
    (tmp_path / "b.toml").write_text(trajectory.to_toml(trajectory.load_profile("paper")))
    assert trajectory.load_profile(tmp_path / "b.toml").segments == trajectory.load_profile("paper").segments
    (tmp_path / "bad.csv").write_text("5000,0.4\n4000,0.9\n")
    with pytest.raises(trajectory.ProfileError, match="increase"):
        trajectory.load_profile(tmp_path / "bad.csv")
    (tmp_path / "neg.toml").write_text("[[segment]]\ntop_altitude_m = 100\nclimb_mps = -1\n")
    with pytest.raises(trajectory.ProfileError):
        trajectory.load_profile(tmp_path / "neg.toml")
    with pytest.raises(trajectory.ProfileError, match="built-in"):
        trajectory.load_profile("no-such-profile")


@pytest.mark.parametrize("name,content,words", [
    ("cols.csv", "a,b\n1,2\n", "expected top_altitude_m,climb_mps"),  # a header that names other columns
    ("three.csv", "5000,0.4,7\n", "CSV row 1"),
    ("late.csv", "5000,0.4\ntop_altitude_m,climb_mps\n", "CSV row 2"),
    ("junk.csv", b"\xca\xfe\x00\xff", "not UTF-8"),
    ("huge.toml", "#" * (trajectory.PROFILE_MAX_BYTES + 1), "larger than"),
])
def test_a_profile_file_that_is_not_one_is_refused_in_one_line(tmp_path, name, content, words):
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    with pytest.raises(trajectory.ProfileError, match=words) as exc:
        trajectory.load_profile(path)
    assert "\n" not in str(exc.value)
    with pytest.raises(trajectory.ProfileError, match="directory"):
        trajectory.load_profile(tmp_path)


def test_hull_mesh_is_the_double_ellipsoid():
    g = hull.HullGeometry()
    m = hull.build_mesh(g, 8, 12, subdiv=4)
    x, y, z = m.positions.T.astype(float)
    a = np.where(x >= 0, g.a1_m, g.a2_m)
    assert np.allclose((x / a) ** 2 + (y**2 + z**2) / g.b_m**2, 1.0, atol=1e-4)
    assert x.max() == pytest.approx(g.a1_m) and x.min() == pytest.approx(-g.a2_m)
    assert g.volume_m3 == pytest.approx(736, rel=0.01)  # paper §5.1: V = 736 m^3
    # Orientation: row 0 at the nose, column 0 at the top, column 3 (90 deg clockwise from the nose) at +y.
    c0 = m.positions[m.cell_of_vertex == 0].mean(axis=0)
    c3 = m.positions[m.cell_of_vertex == 3].mean(axis=0)
    assert c0[0] > 0 and c0[2] > 0
    assert c3[1] > abs(c3[2])
    # Outward normals and outward triangle winding.
    assert np.all(np.sum(m.normals * m.positions, axis=1) > 0)
    p = m.positions[m.triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    ok = np.sum(n * p.mean(axis=1), axis=1) >= -1e-6
    assert ok.mean() > 0.99


def test_hull_colours_follow_the_map():
    m = hull.build_mesh(hull.HullGeometry(), 8, 12, subdiv=2)
    ck = [25000] * 96
    ck[5] = 33000
    k = hull.map_to_kelvin(ck, 8, 12)
    assert k[0, 5] == 330 and k[1, 0] == 250
    col = hull.vertex_colors(m, k, 190, 330)
    hot = col[m.cell_of_vertex == 5]
    cold = col[m.cell_of_vertex == 0]
    assert (hot == hot[0]).all() and hot[0, :3].sum() > cold[0, :3].sum()


def test_power_model():
    pm = PropellerModel(diameter_m=2.0, n_rotors=1, figure_of_merit=1.0)
    rho = 101325 / (287.05 * 288.15)
    # Hover: P = T^1.5 / sqrt(2 rho A)
    assert pm.power_w(100.0, 0.0, 101325, 288.15) == pytest.approx(100**1.5 / np.sqrt(2 * rho * np.pi), rel=1e-6)
    # Climb adds T v at least; zero thrust costs nothing; thinner air costs more.
    assert pm.power_w(100.0, 2.0, 101325, 288.15) > pm.power_w(100.0, 0.0, 101325, 288.15) + 100 * 2.0 * 0.5
    assert pm.power_w(0.0, 1.0, 101325, 288.15) == 0
    assert pm.power_w(100.0, 1.0, 5500, 216.65) > pm.power_w(100.0, 1.0, 101325, 288.15)


def test_tlog_flushes_within_a_second(tmp_path):
    clock = TlogClock()
    w = TlogWriter(tmp_path / "x.tlog", clock, flush_period_s=0.5)
    mav = mavlink.MAVLink(None, 1, 1)
    for i in range(10):
        w.record(mavlink.MAVLink_heartbeat_message(1, 2, 3, i, 4, 3).pack(mav))
    assert (tmp_path / "x.tlog").stat().st_size == 0  # buffered
    clock.t = 1.0
    w.tick(clock.t)
    assert (tmp_path / "x.tlog").stat().st_size > 0
    recs = list(read_tlog(tmp_path / "x.tlog"))
    assert [m.custom_mode for _, m in recs] == list(range(10))
    assert recs[0][0] == 1_700_000_000_000_000
    w.close()


def test_flight_recorder_compacts_rows():
    from gcs.flightdata import FlightRecorder
    from gcs.linkstats import SequenceTracker

    r = FlightRecorder(SequenceTracker())
    for i in range(20000):
        r.on_message(mavlink.MAVLink_envelope_status_message(i * 100, *([1.0] * 16), float(i), 0, 2))
    fd = r.flight()
    assert len(fd) == 20000 and len(r._chunks) == 2
    assert np.array_equal(fd.es["altitude_m"], np.arange(20000.0)) and fd.t_s[-1] == 1999.9


def test_tlog_readable_by_mavlogdump(tmp_path):
    import os
    import subprocess
    import sys
    from pathlib import Path

    clock = TlogClock()
    w = TlogWriter(tmp_path / "d.tlog", clock)
    mav = mavlink.MAVLink(None, 1, 1)
    for i in range(5):
        w.record(mavlink.MAVLink_envelope_status_message(i * 100, *([350.0] * 16), 1000.0 + i, 0, 2).pack(mav))
    w.close()
    tool = Path(sys.executable).with_name("mavlogdump.py")
    code = ("import sys, runpy, mavlink_dialect; sys.argv = ['mavlogdump.py', '--dialect', 'airship', sys.argv[1]]; "
            f"runpy.run_path({str(tool)!r}, run_name='__main__')")
    r = subprocess.run([sys.executable, "-c", code, str(tmp_path / "d.tlog")], capture_output=True, text=True,
                       timeout=60, env=dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2])))
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("ENVELOPE_STATUS") == 5 and "altitude_m : 1004.0" in r.stdout


def test_tlog_on_disk_is_never_more_than_half_a_second_behind(tmp_path):
    """What the OS holds survives a SIGKILL: with records only (no ticks), the file lags <= 0.5 s."""
    clock = TlogClock()
    path = tmp_path / "k.tlog"
    w = TlogWriter(path, clock)
    mav = mavlink.MAVLink(None, 1, 1)
    frame = bytes(mavlink.MAVLink_heartbeat_message(1, 2, 3, 0, 4, 3).pack(mav))
    rec = 8 + len(frame)
    for i in range(500):  # 100 Hz for 5 s
        clock.t = i * 0.01
        w.record(frame)
        on_disk = path.stat().st_size // rec
        assert on_disk >= sum(1 for k in range(i + 1) if k * 0.01 <= clock.t - 0.5 + 1e-9), (i, on_disk)
    w.close()


def test_tlog_survives_sigkill_minus_at_most_half_a_second(tmp_path):
    """A writer process killed with SIGKILL: every record older than 0.5 s (its clock) is on disk."""
    import os
    import signal
    import subprocess
    import sys

    code = (
        "import sys, time\n"
        "from gcs.tlog import TlogWriter\n"
        "from mavlink_dialect import mavlink\n"
        "class C:\n"
        "    t = 0.0\n"
        "    def monotonic_s(self): return self.t\n"
        "    def epoch_us(self): return 1_700_000_000_000_000 + int(self.t * 1e6)\n"
        "c = C(); w = TlogWriter(sys.argv[1], c)\n"
        "f = bytes(mavlink.MAVLink_heartbeat_message(1, 2, 3, 0, 4, 3).pack(mavlink.MAVLink(None, 1, 1)))\n"
        "for i in range(100000):\n"
        "    c.t = i * 0.01\n"
        "    w.record(f)\n"
        "    print(i, flush=True)\n"
        "    time.sleep(0.001)\n")
    path = tmp_path / "kill.tlog"
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen([sys.executable, "-c", code, str(path)], stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(root)})
    try:
        last = -1
        while last < 300:
            last = int(proc.stdout.readline())
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    stamps = [t for t, _ in read_tlog(path)]
    assert len(stamps) >= last + 1 - 50  # at most 0.5 s (50 records at 100 Hz) lost
    assert stamps == sorted(stamps)


@pytest.mark.parametrize("mode,target,words", [
    ("connect", "nonsense", "invalid endpoint"),
    ("save", "/proc/no-such-dir/x.rrd", "--rerun save /proc/no-such-dir/x.rrd"),
])
def test_a_rerun_target_rerun_refuses_is_a_one_line_rerun_error(mode, target, words):
    from gcs.rerun_log import RerunError, open_recording

    with pytest.raises(RerunError, match=words) as exc:
        open_recording(mode, target)
    assert "\n" not in str(exc.value)


def test_a_device_as_profile_is_refused_without_reading_it():
    """/dev/zero has size 0 to stat and no end: refused as not a regular file, not read into memory."""
    with pytest.raises(trajectory.ProfileError, match="not a regular file"):
        trajectory.load_profile("/dev/zero")
