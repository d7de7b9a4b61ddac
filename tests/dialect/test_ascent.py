"""One profile <-> mission encoding and one set of rules, used by the vehicle and the ground station."""

import math

import pytest

from firmware_sim.mission import AscentProfile, AscentSegment
from firmware_sim.services.missions import Item, MissionError, items_from_profile, profile_from_items
from gcs import trajectory
from gcs.mission import MissionItem
from mavlink_dialect import ascent, mavlink as M

SPD, WP = M.MAV_CMD_DO_CHANGE_SPEED, M.MAV_CMD_NAV_WAYPOINT
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
WIDE = (0.01, 10.0, 40000.0)  # the vehicle's parameter ranges at their widest


def speed(v, kind=2):
    return (M.MAV_FRAME_MISSION, SPD, float(kind), float(v), 0.0)


def wp(z, frame=REL):
    return (frame, WP, 0.0, 0.0, float(z))


CASES = {
    "paper": ([speed(0.5), wp(7000), speed(1.0), wp(20000)], None),
    "keeps the previous speed": ([speed(0.5), wp(7000), wp(9000)], None),
    "trailing speed item": ([speed(0.5), wp(7000), speed(1.0)], M.MAV_MISSION_INVALID_SEQUENCE),
    "waypoint first": ([wp(7000), speed(1.0), wp(9000)], M.MAV_MISSION_INVALID_SEQUENCE),
    "empty": ([], M.MAV_MISSION_INVALID_SEQUENCE),
    "speed type": ([speed(0.5, kind=1), wp(7000)], M.MAV_MISSION_INVALID_PARAM1),
    "zero speed": ([speed(0.0), wp(7000)], M.MAV_MISSION_INVALID_PARAM2),
    "nan speed": ([speed(math.nan), wp(7000)], M.MAV_MISSION_INVALID_PARAM2),
    "descending": ([speed(0.5), wp(7000), wp(6000)], M.MAV_MISSION_INVALID_PARAM7),
    "negative altitude": ([speed(0.5), wp(-5)], M.MAV_MISSION_INVALID_PARAM7),
    "inf altitude": ([speed(0.5), wp(math.inf)], M.MAV_MISSION_INVALID_PARAM7),
    "frame": ([speed(0.5), wp(7000, frame=M.MAV_FRAME_GLOBAL_INT)], M.MAV_MISSION_UNSUPPORTED_FRAME),
    "other command": ([speed(0.5), (REL, M.MAV_CMD_NAV_LAND, 0.0, 0.0, 0.0)], M.MAV_MISSION_UNSUPPORTED),
}


def vehicle_side(rows):
    items = [Item(f, c, p1, p2, 0.0, 0.0, 0, 0, z) for f, c, p1, p2, z in rows]
    try:
        profile, _ = profile_from_items(items, *WIDE)
    except MissionError as exc:
        return exc.result
    return profile.segments


def gcs_side(rows):
    items = [MissionItem(c, f, p1, p2, z=z) for f, c, p1, p2, z in rows]
    try:
        return trajectory.from_mission(items).segments
    except trajectory.ProfileError as exc:
        return exc.result


@pytest.mark.parametrize("name", CASES)
def test_vehicle_and_gcs_apply_the_same_rules(name):
    rows, result = CASES[name]
    got_v, got_g = vehicle_side(rows), gcs_side(rows)
    assert got_v == got_g
    if result is None:
        assert isinstance(got_v, tuple) and got_v
    else:
        assert got_v == result


def test_encodings_are_one():
    prof = AscentProfile((AscentSegment(5000.0, 0.4), AscentSegment(20000.0, 0.9)))
    v_items, wp_seqs = items_from_profile(prof)
    g_items = trajectory.to_mission(trajectory.Profile("x", prof.segments))
    assert [(i.frame, i.command, i.param1, i.param2, i.param3, i.z) for i in v_items] == \
        [(i.frame, i.command, i.param1, i.param2, i.param3, i.z) for i in g_items] == list(ascent.encode(prof.segments))
    assert wp_seqs == [1, 3] and trajectory.Segment is AscentSegment is ascent.Segment


def test_vehicle_limits_come_on_top_of_the_shared_rules():
    rows = [speed(5.0), wp(7000)]
    assert isinstance(gcs_side(rows), tuple)  # the GCS does not know the vehicle's ASC_VMAX_MPS
    items = [Item(f, c, p1, p2, 0.0, 0.0, 0, 0, z) for f, c, p1, p2, z in rows]
    with pytest.raises(MissionError) as exc:
        profile_from_items(items, 0.1, 3.0, 25000.0)
    assert exc.value.result == M.MAV_MISSION_INVALID_PARAM2
    ok, why = AscentProfile((AscentSegment(7000.0, 5.0),)).validate(0.1, 3.0, 25000.0)
    assert not ok and "climb 5 m/s outside [0.1, 3]" in why
