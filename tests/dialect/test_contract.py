"""The contract in code comes from the generated dialect, and both ends use it."""

from firmware_sim import alarms, phases
from gcs import telemetry
from mavlink_dialect import mavlink
from mavlink_dialect.contract import FILM_MAP_CELLS, HIL_GRAVITY_MPS2, Alarm, EnvelopeFlags, Phase, Severity, \
    alarm_names, phase_name


def test_enums_are_the_xml_entries():
    assert [(p.name, p.value) for p in Phase] == [
        (e.name.removeprefix("AIRSHIP_PHASE_"), v) for v, e in sorted(mavlink.enums["AIRSHIP_PHASE"].items())
        if not e.name.endswith("ENUM_END")]
    assert {a.value for a in Alarm} == {v for v, e in mavlink.enums["AIRSHIP_ALARM"].items()
                                        if not e.name.endswith("ENUM_END")}
    assert EnvelopeFlags.RESET == mavlink.ENVELOPE_SENSOR_FLAGS_RESET
    assert Severity.WARNING == mavlink.MAV_SEVERITY_WARNING and Severity.INFO == mavlink.MAV_SEVERITY_INFO
    assert FILM_MAP_CELLS == 96 and HIL_GRAVITY_MPS2 == 9.80665


def test_firmware_and_gcs_agree_with_the_contract():
    assert phases.NAMES == tuple(p.name for p in Phase)
    assert (phases.IDLE, phases.ABORT) == (Phase.IDLE, Phase.ABORT)
    assert set(alarms.NAMES) == {a.value for a in Alarm}
    assert {v: n for v, n in telemetry.PHASE_NAMES.items()} == {p.value: p.name for p in Phase}
    assert dict(telemetry.ALARM_NAMES) == {a.value: a.name for a in Alarm}


def test_names_of_unknown_values():
    assert phase_name(2) == "ASCENT" and phase_name(42) == "PHASE_42"
    assert alarm_names(Alarm.SENSOR_REJECTED | 1 << 12) == ["SENSOR_REJECTED", "BIT12"]
