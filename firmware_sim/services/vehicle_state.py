"""How the vehicle's phase and alarms read in standard MAVLink fields, for clients that know no dialect.

HEARTBEAT.system_status (MAV_STATE), SYS_STATUS sensor presence and health, and
EXTENDED_SYS_STATE's landed state, as QGC, MAVProxy and MAVSDK interpret them. SYS_STATUS reports
only the sensors the vehicle has, plus PREARM_CHECK (healthy when arming would pass) and, as
ArduPilot does, a healthy-but-absent GEOFENCE bit (no fence means no breach).
"""

from __future__ import annotations

from firmware_sim.phases import ON_GROUND_M
from firmware_sim.records import HIL_GPS_CHANNELS, MEASURED_CHANNELS, SensorChannel
from mavlink_dialect import mavlink

M = mavlink

_SYS_SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
    | M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
)
SYS_PRESENT = _SYS_SENSORS | M.MAV_SYS_STATUS_PREARM_CHECK
#: Not present, never breached: without the health bit MAVProxy reports "fence breach".
SYS_HEALTH_ALWAYS = M.MAV_SYS_STATUS_GEOFENCE
_FLYING = (M.AIRSHIP_PHASE_ASCENT, M.AIRSHIP_PHASE_DECELERATION, M.AIRSHIP_PHASE_HOLD)


#: SYS_STATUS health bits each alarm clears (the failsafes' sensor report).
_ALARM_UNHEALTHY = (
    (M.AIRSHIP_ALARM_SENSOR_TIMEOUT, _SYS_SENSORS),
    (M.AIRSHIP_ALARM_DP_SENSOR_FAULT, M.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE),
    (M.AIRSHIP_ALARM_ALT_MISMATCH, M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
    (M.AIRSHIP_ALARM_TIME_JUMP, _SYS_SENSORS),
    (M.AIRSHIP_ALARM_THRUST_INEFFECTIVE, M.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
)


#: SYS_STATUS sensor bits of the channels each one measures: a rejected channel condemns its own sensor only.
#: Channels with no SYS_STATUS sensor (temperatures, ballonet, film) show in PREARM_CHECK alone.
_CHANNEL_SENSORS = (
    ((SensorChannel.P_ATM | SensorChannel.P_IN).value, M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
    ((SensorChannel.DP | SensorChannel.P_IN).value, M.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE),
    (HIL_GPS_CHANNELS, M.MAV_SYS_STATUS_SENSOR_GPS),
    (SensorChannel.ACCEL_UP.value, M.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
)


def system_status(phase: int, alarms: int = 0) -> int:
    """MAV_STATE: EMERGENCY in ABORT, CRITICAL while a failsafe is active, else ACTIVE in flight."""
    if phase == M.AIRSHIP_PHASE_ABORT:
        return M.MAV_STATE_EMERGENCY
    if alarms & M.AIRSHIP_ALARM_FAILSAFE:
        return M.MAV_STATE_CRITICAL
    if phase in _FLYING:
        return M.MAV_STATE_ACTIVE
    return M.MAV_STATE_STANDBY


def sensor_health(tel) -> int:
    """SYS_STATUS onboard_control_sensors_health: all present sensors, less those whose channels are rejected
    and those an alarm condemns; PREARM_CHECK while arming's sensor check passes. No frame yet, stale frames
    or a time fault (no channel to blame) condemn them all."""
    health = SYS_PRESENT
    if not tel.sensors_healthy:
        rejected = getattr(tel, "sensors_rejected", 0) & MEASURED_CHANNELS
        if not rejected:
            return 0
        health &= ~M.MAV_SYS_STATUS_PREARM_CHECK
        for channels, sensor in _CHANNEL_SENSORS:
            if rejected & channels:
                health &= ~sensor
    alarms = int(tel.alarms)
    for bit, sensors in _ALARM_UNHEALTHY:
        if alarms & bit:
            health &= ~sensors
    return health


def landed_state(phase: int, altitude_agl_m: float) -> int:
    """MAV_LANDED_STATE: in the air whenever a flying phase runs or the hull is off the ground."""
    if phase in _FLYING:
        return M.MAV_LANDED_STATE_IN_AIR
    if phase == M.AIRSHIP_PHASE_ABORT and not altitude_agl_m <= ON_GROUND_M:
        return M.MAV_LANDED_STATE_IN_AIR  # NaN altitude: assume the worst
    return M.MAV_LANDED_STATE_ON_GROUND
