"""Airship phases as MAVLink flight modes (HEARTBEAT.custom_mode, DO_SET_MODE, SET_MODE).

``custom_mode`` uses PX4's layout, which every client that does not know the
vehicle (MAVSDK, QGC's generic firmware plugin) decodes: main mode in bits 16-23,
sub mode in bits 24-31; bits 8-15, which PX4 leaves zero, carry the
AIRSHIP_PHASE value. So MAVSDK reads HOLD as ``HOLD``, ASCENT as ``MISSION``,
IDLE/ARMED as ``READY``, ABORT as ``LAND``, and a client that knows the airship
(MAVProxy with ``--dialect airship``, this project's GCS) reads the phase itself.

A mode request names its target in one of this vehicle's own encodings: a whole
custom_mode as HEARTBEAT reports it (MAVProxy's ``mode HOLD``, this project's GCS), or
PX4's ``(main, sub)`` pair of AUTO.MISSION / AUTO.LOITER / AUTO.LAND, the modes a generic
client reads in HEARTBEAT (MAVSDK sends them as DO_SET_MODE param2/param3, or whole in
SET_MODE). A bare phase number is not accepted: it cannot be told apart from another
autopilot's mode number (PX4 1 = MANUAL, 2 = ALTCTL; ArduPilot Blimp 1 = MANUAL,
2 = VELOCITY), which would then arm or launch the vehicle. COMMAND_LONG carries a whole
custom_mode as a float32, exact only to about 2^-24 of its value (and receivers may round
it to 7 significant digits): hence bits 8-15, not 0-7, and a tolerance of
``WHOLE_MODE_TOLERANCE``.
"""

from __future__ import annotations

from typing import NamedTuple

from mavlink_dialect import mavlink as _m
from mavlink_dialect.contract import Phase

#: AIRSHIP_PHASE names by value, from airship.xml (the contract's Phase).
PHASE_NAMES = tuple(p.name for p in sorted(Phase))
IDLE, ARMED, ASCENT, DECELERATION, HOLD, ABORT = (
    _m.AIRSHIP_PHASE_IDLE, _m.AIRSHIP_PHASE_ARMED, _m.AIRSHIP_PHASE_ASCENT,
    _m.AIRSHIP_PHASE_DECELERATION, _m.AIRSHIP_PHASE_HOLD, _m.AIRSHIP_PHASE_ABORT,
)

WHOLE_MODE_TOLERANCE = 64
PX4_MAIN_AUTO = 4
PX4_SUB_READY, PX4_SUB_LOITER, PX4_SUB_MISSION, PX4_SUB_LAND = 1, 3, 4, 6


class Px4Mode(NamedTuple):
    main: int
    sub: int


#: The PX4 mode a generic client shows for each phase.
PX4_OF_PHASE = {
    IDLE: Px4Mode(PX4_MAIN_AUTO, PX4_SUB_READY),
    ARMED: Px4Mode(PX4_MAIN_AUTO, PX4_SUB_READY),
    ASCENT: Px4Mode(PX4_MAIN_AUTO, PX4_SUB_MISSION),
    DECELERATION: Px4Mode(PX4_MAIN_AUTO, PX4_SUB_MISSION),
    HOLD: Px4Mode(PX4_MAIN_AUTO, PX4_SUB_LOITER),
    ABORT: Px4Mode(PX4_MAIN_AUTO, PX4_SUB_LAND),
}
#: The phase a PX4 mode request asks for (READY is ambiguous: the arm state decides it).
PHASE_OF_PX4 = {
    Px4Mode(PX4_MAIN_AUTO, PX4_SUB_MISSION): ASCENT,
    Px4Mode(PX4_MAIN_AUTO, PX4_SUB_LOITER): HOLD,
    Px4Mode(PX4_MAIN_AUTO, PX4_SUB_LAND): ABORT,
}


def custom_mode(phase: int) -> int:
    """HEARTBEAT.custom_mode of a phase."""
    px4 = PX4_OF_PHASE.get(phase, Px4Mode(0, 0))
    return px4_custom_mode(px4) | ((phase & 0xFF) << 8)


def phase_of_custom_mode(mode: int) -> int | None:
    """Phase from a HEARTBEAT.custom_mode (None if it is not one of ours)."""
    phase = (mode >> 8) & 0xFF
    if 0 <= phase < len(PHASE_NAMES) and mode == custom_mode(phase):
        return phase
    return None


def px4_custom_mode(px4: Px4Mode) -> int:
    """A PX4 mode as a whole custom_mode (what a PX4 client sends in SET_MODE)."""
    return (px4.sub << 24) | (px4.main << 16)


def requested_phase(mode: int, sub_mode: int = 0) -> int | None:
    """Target phase of a mode request (see the module docstring); None if it names none."""
    if mode < 0 or sub_mode < 0:
        return None
    if mode < 256:  # param2/param3 as PX4's (main, sub); never a bare phase number
        return PHASE_OF_PX4.get(Px4Mode(mode, sub_mode))
    if sub_mode:  # a whole custom_mode has no sub mode beside it
        return None
    # phases sit 256 apart; a float32 round trip moves a value < 64
    for phase in range(len(PHASE_NAMES)):
        if abs(custom_mode(phase) - mode) <= WHOLE_MODE_TOLERANCE:
            return phase
    for px4, phase in PHASE_OF_PX4.items():
        if abs(px4_custom_mode(px4) - mode) <= WHOLE_MODE_TOLERANCE:
            return phase
    return None


def describe_request(mode: int, sub_mode: int = 0) -> str:
    """A mode request's numbers as PX4's layout reads them, for a refusal text."""
    if 0 <= mode < 256:
        return f"{mode}/{sub_mode} (custom main {mode} sub {sub_mode})"
    return f"{mode}/{sub_mode} (custom main {(mode >> 16) & 0xFF} sub {(mode >> 24) & 0xFF})"


def mode_names() -> dict[int, str]:
    """custom_mode -> phase name, the table pymavlink/MAVProxy look modes up in."""
    return {custom_mode(p): name for p, name in enumerate(PHASE_NAMES)}


def phase_by_name(name: str) -> int | None:
    name = name.strip().upper()
    return PHASE_NAMES.index(name) if name in PHASE_NAMES else None
