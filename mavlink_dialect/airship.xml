<?xml version="1.0"?>
<!--
  airship-sitl MAVLink dialect.

  Defines only what common.xml lacks for a stratospheric airship whose onboard
  computer holds the envelope pressure difference (dP = P_in - P_atm) with an
  exhaust valve and the climb rate with vertical thrust.

  ID range: messages 52500-52599, commands 52500-52599. pymavlink 2.4.50's
  all.xml marks 52100-59999 as the next range to allocate; no bundled dialect
  uses 52500-52599 (tests/dialect checks this against every bundled XML).
  MAVLink 2 only (ids > 255).
-->
<mavlink>
  <include>common.xml</include>
  <version>3</version>
  <dialect>52</dialect>
  <enums>
    <enum name="AIRSHIP_PHASE">
      <description>Mission phase of the airship; sent as HEARTBEAT.custom_mode and ENVELOPE_STATUS.phase.</description>
      <entry value="0" name="AIRSHIP_PHASE_IDLE">
        <description>On the ground, disarmed. Actuators off.</description>
      </entry>
      <entry value="1" name="AIRSHIP_PHASE_ARMED">
        <description>On the ground, armed, waiting for takeoff. The ECS already holds dP.</description>
      </entry>
      <entry value="2" name="AIRSHIP_PHASE_ASCENT">
        <description>Climbing along the velocity reference (paper eq 35-36).</description>
      </entry>
      <entry value="3" name="AIRSHIP_PHASE_DECELERATION">
        <description>Decelerating to the ceiling (paper eq 37).</description>
      </entry>
      <entry value="4" name="AIRSHIP_PHASE_HOLD">
        <description>Holding altitude (at the ceiling or on request).</description>
      </entry>
      <entry value="5" name="AIRSHIP_PHASE_ABORT">
        <description>Mission aborted: thrust off, the ECS keeps dP in the safe band.</description>
      </entry>
    </enum>
    <enum name="AIRSHIP_ALARM" bitmask="true">
      <description>Alarm flags of ENVELOPE_STATUS.alarms.</description>
      <entry value="1" name="AIRSHIP_ALARM_BALLONET_EMPTY">
        <description>The ballonet holds no more air: dP can no longer be held by exhausting.</description>
      </entry>
      <entry value="2" name="AIRSHIP_ALARM_DP_OUT_OF_BAND">
        <description>dP is outside the safe band (parameters DP_BAND_MIN / DP_BAND_MAX).</description>
      </entry>
      <entry value="4" name="AIRSHIP_ALARM_THRUST_SATURATED">
        <description>The flight control system asks for thrust outside the actuator's range.</description>
      </entry>
      <entry value="8" name="AIRSHIP_ALARM_VALVE_SATURATED">
        <description>The environment control system asks for more flow than the fully open valve passes.</description>
      </entry>
      <entry value="16" name="AIRSHIP_ALARM_CLIMB_RUNAWAY">
        <description>The climb rate has left its reference by more than the tracking band and thrust cannot correct it.</description>
      </entry>
      <entry value="32" name="AIRSHIP_ALARM_SENSOR_TIMEOUT">
        <description>No sensor frame arrived within the allowed time.</description>
      </entry>
      <entry value="64" name="AIRSHIP_ALARM_SENSOR_REJECTED">
        <description>A sensor channel has failed validation (not finite, outside its physical range, time not moving forward, frame sequence broken) for longer than FS_SENS_REJ_S; its last good value is being used.</description>
      </entry>
    </enum>
    <enum name="ENVELOPE_SENSOR_FLAGS" bitmask="true">
      <description>Flags of ENVELOPE_SENSORS.flags, set by the plant or the sensor hardware.</description>
      <entry value="1" name="ENVELOPE_SENSOR_FLAGS_BALLONET_EMPTY">
        <description>The ballonet fill sensor reads empty.</description>
      </entry>
      <entry value="2" name="ENVELOPE_SENSOR_FLAGS_RESET">
        <description>The plant was reset; frame_seq restarts at 0.</description>
      </entry>
    </enum>
    <enum name="MAV_CMD">
      <entry value="52500" name="MAV_CMD_AIRSHIP_SET_DP_TARGET" hasLocation="false" isDestination="false">
        <description>Set the envelope pressure-difference target. The ECS reference moves to the new target along a first-order transition.</description>
        <param index="1" label="dP target" units="Pa" minValue="0">New dP target. 0 returns to the built-in reference of paper eq 34.</param>
        <param index="2" label="Time constant" units="s" minValue="0">Time constant of the transition to the new target; 0 uses the parameter DP_TGT_TAU_S.</param>
        <param index="3">Reserved (0)</param>
        <param index="4">Reserved (0)</param>
        <param index="5">Reserved (0)</param>
        <param index="6">Reserved (0)</param>
        <param index="7">Reserved (0)</param>
      </entry>
      <entry value="52501" name="MAV_CMD_AIRSHIP_ABORT" hasLocation="false" isDestination="false">
        <description>Abort the mission: thrust off, the ECS keeps holding dP.</description>
        <param index="1">Reserved (0)</param>
        <param index="2">Reserved (0)</param>
        <param index="3">Reserved (0)</param>
        <param index="4">Reserved (0)</param>
        <param index="5">Reserved (0)</param>
        <param index="6">Reserved (0)</param>
        <param index="7">Reserved (0)</param>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="52500" name="ENVELOPE_SENSORS">
      <description>Plant (or sensor hardware) to flight computer: the envelope sensors that HIL_SENSOR cannot carry. Sent once per simulation frame, with the same time_usec as that frame's HIL_SENSOR; frame_seq counts frames so that the firmware detects loss, duplicates and a reset.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (simulation time since plant start).</field>
      <field type="uint32_t" name="frame_seq">Frame counter, +1 per plant step, 0 after a reset.</field>
      <field type="float" name="t_air_k" units="K">Ballonet air temperature.</field>
      <field type="float" name="t_he_k" units="K">Helium temperature.</field>
      <field type="float" name="t_atm_k" units="K">Outside air temperature.</field>
      <field type="float" name="p_in_pa" units="Pa">Absolute internal pressure (P_atm + dP), as a full-resolution float.</field>
      <field type="float" name="ballonet_volume_m3" units="m^3">Air volume in the ballonet.</field>
      <field type="float" name="film_t_min_k" units="K">Coldest film temperature sensor.</field>
      <field type="float" name="film_t_mean_k" units="K">Area-weighted mean film temperature.</field>
      <field type="float" name="film_t_max_k" units="K">Hottest film temperature sensor.</field>
      <field type="uint8_t" name="flags" enum="ENVELOPE_SENSOR_FLAGS" display="bitmask">Sensor flags.</field>
    </message>
    <message id="52501" name="ENVELOPE_STATUS">
      <description>Flight computer to ground station: the envelope and climb state with the controllers' references (paper figures 6-16).</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (simulation time since firmware boot).</field>
      <field type="float" name="dp_pa" units="Pa">Pressure difference P_in - P_atm (eq 4).</field>
      <field type="float" name="dp_ref_pa" units="Pa">Pressure-difference reference (eq 34 or the commanded target).</field>
      <field type="float" name="p_in_pa" units="Pa">Internal pressure.</field>
      <field type="float" name="p_atm_pa" units="Pa">Atmospheric pressure.</field>
      <field type="float" name="t_air_k" units="K">Ballonet air temperature.</field>
      <field type="float" name="t_he_k" units="K">Helium temperature.</field>
      <field type="float" name="t_atm_k" units="K">Atmosphere temperature.</field>
      <field type="float" name="film_t_min_k" units="K">Film temperature, minimum.</field>
      <field type="float" name="film_t_mean_k" units="K">Film temperature, area-weighted mean.</field>
      <field type="float" name="film_t_max_k" units="K">Film temperature, maximum.</field>
      <field type="float" name="m_air_kg" units="kg">Ballonet air mass (firmware estimate).</field>
      <field type="float" name="m_air_rate_kgps" units="kg/s">Ballonet air mass rate, negative while exhausting (eq 44).</field>
      <field type="float" name="valve_opening">Exhaust valve opening f_air, 0..1 (eq 45).</field>
      <field type="float" name="thrust_n" units="N">Commanded vertical thrust (eq 51).</field>
      <field type="float" name="climb_mps" units="m/s">Climb rate v, up positive.</field>
      <field type="float" name="climb_ref_mps" units="m/s">Climb-rate reference r_v (eq 35-37).</field>
      <field type="float" name="altitude_m" units="m">Altitude above the launch site.</field>
      <field type="uint16_t" name="alarms" enum="AIRSHIP_ALARM" display="bitmask">Active alarms.</field>
      <field type="uint8_t" name="phase" enum="AIRSHIP_PHASE">Mission phase.</field>
    </message>
    <message id="52502" name="FILM_TEMPERATURE_MAP">
      <description>Coarse map of the film temperature: rows along the hull axis (nose to tail), columns around the circumference starting at the top and going clockwise seen from the nose. Sent plant to flight computer and flight computer to ground station at a low rate.</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (simulation time).</field>
      <field type="uint8_t" name="rows">Number of rows used (at most 8).</field>
      <field type="uint8_t" name="cols">Number of columns used (at most 12).</field>
      <field type="uint16_t[96]" name="temperature_ck" units="cK">Film temperature in centikelvin, row-major; 0 for unused cells.</field>
    </message>
  </messages>
</mavlink>
