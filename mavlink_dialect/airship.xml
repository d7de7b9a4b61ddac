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
      <entry value="128" name="AIRSHIP_ALARM_DP_SENSOR_FAULT">
        <description>The measured dP disagrees with the dP predicted from the gas state (helium mass, T_He, ballonet volume, P_atm): dP sensor stuck or drifting (or a leak).</description>
      </entry>
      <entry value="256" name="AIRSHIP_ALARM_ALT_MISMATCH">
        <description>GPS altitude disagrees with the barometric altitude from P_atm.</description>
      </entry>
      <entry value="512" name="AIRSHIP_ALARM_TEMP_IMPLAUSIBLE">
        <description>A temperature reading lies outside its physical bounds.</description>
      </entry>
      <entry value="1024" name="AIRSHIP_ALARM_TIME_JUMP">
        <description>Sensor frame time or frame sequence jumped (backwards, or forward without the frames in between).</description>
      </entry>
      <entry value="2048" name="AIRSHIP_ALARM_VALVE_INEFFECTIVE">
        <description>dP keeps rising with the valve commanded fully open, or keeps falling with it commanded closed.</description>
      </entry>
      <entry value="4096" name="AIRSHIP_ALARM_THRUST_INEFFECTIVE">
        <description>The measured acceleration does not follow the commanded thrust.</description>
      </entry>
      <entry value="8192" name="AIRSHIP_ALARM_GCS_LINK_LOST">
        <description>No ground-station heartbeat within FS_GCS_TIMEOUT.</description>
      </entry>
      <entry value="16384" name="AIRSHIP_ALARM_FAILSAFE">
        <description>A failsafe is active (see STATUSTEXT for its action).</description>
      </entry>
      <entry value="32768" name="AIRSHIP_ALARM_FRAME_LOSS">
        <description>More than PLS_LOSS_PCT percent of the plant's frames were lost over the last PLS_LOSS_S.</description>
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
    <enum name="AIRSHIP_FAULT_TARGET">
      <description>What a plant fault acts on (MAV_CMD_AIRSHIP_FAULT param2, AIRSHIP_FAULT.target); sensor channels are named as in the plant's sensor frame.</description>
      <entry value="0" name="AIRSHIP_FAULT_TARGET_P_ATM_PA">
        <description>Sensor channel p_atm_pa.</description>
      </entry>
      <entry value="1" name="AIRSHIP_FAULT_TARGET_DP_PA">
        <description>Sensor channel dp_pa.</description>
      </entry>
      <entry value="2" name="AIRSHIP_FAULT_TARGET_T_AIR_K">
        <description>Sensor channel t_air_k.</description>
      </entry>
      <entry value="3" name="AIRSHIP_FAULT_TARGET_T_HE_K">
        <description>Sensor channel t_he_k.</description>
      </entry>
      <entry value="4" name="AIRSHIP_FAULT_TARGET_T_ATM_K">
        <description>Sensor channel t_atm_k.</description>
      </entry>
      <entry value="5" name="AIRSHIP_FAULT_TARGET_GPS_ALTITUDE_M">
        <description>Sensor channel gps_altitude_m.</description>
      </entry>
      <entry value="6" name="AIRSHIP_FAULT_TARGET_GPS_CLIMB_MPS">
        <description>Sensor channel gps_climb_mps.</description>
      </entry>
      <entry value="7" name="AIRSHIP_FAULT_TARGET_ACCEL_UP_MPS2">
        <description>Sensor channel accel_up_mps2.</description>
      </entry>
      <entry value="8" name="AIRSHIP_FAULT_TARGET_BALLONET_VOLUME_M3">
        <description>Sensor channel ballonet_volume_m3.</description>
      </entry>
      <entry value="9" name="AIRSHIP_FAULT_TARGET_FILM_T_MIN_K">
        <description>Sensor channel film_t_min_k.</description>
      </entry>
      <entry value="10" name="AIRSHIP_FAULT_TARGET_FILM_T_MEAN_K">
        <description>Sensor channel film_t_mean_k.</description>
      </entry>
      <entry value="11" name="AIRSHIP_FAULT_TARGET_FILM_T_MAX_K">
        <description>Sensor channel film_t_max_k.</description>
      </entry>
      <entry value="12" name="AIRSHIP_FAULT_TARGET_VALVE">
        <description>Exhaust valve.</description>
      </entry>
      <entry value="13" name="AIRSHIP_FAULT_TARGET_THRUST">
        <description>Vertical thrust.</description>
      </entry>
      <entry value="14" name="AIRSHIP_FAULT_TARGET_HELIUM">
        <description>Helium in the envelope (leak).</description>
      </entry>
      <entry value="15" name="AIRSHIP_FAULT_TARGET_BALLONET">
        <description>Ballonet air (leak).</description>
      </entry>
      <entry value="16" name="AIRSHIP_FAULT_TARGET_HIL">
        <description>The HIL frames themselves (loss, delay, time offset, sequence jump).</description>
      </entry>
    </enum>
    <enum name="AIRSHIP_FAULT_KIND">
      <description>Kind of a plant fault (MAV_CMD_AIRSHIP_FAULT param3, AIRSHIP_FAULT.kind).</description>
      <entry value="0" name="AIRSHIP_FAULT_KIND_STUCK">
        <description>Sensor holds its value at onset.</description>
      </entry>
      <entry value="1" name="AIRSHIP_FAULT_KIND_BIAS">
        <description>Sensor offset by magnitude (step).</description>
      </entry>
      <entry value="2" name="AIRSHIP_FAULT_KIND_DRIFT">
        <description>Sensor offset grows by magnitude per second.</description>
      </entry>
      <entry value="3" name="AIRSHIP_FAULT_KIND_NOISE">
        <description>Gaussian noise of standard deviation magnitude added.</description>
      </entry>
      <entry value="4" name="AIRSHIP_FAULT_KIND_DROPOUT">
        <description>Sensor delivers no reading (NaN; HIL_SENSOR/HIL_GPS omitted once all their channels are out).</description>
      </entry>
      <entry value="5" name="AIRSHIP_FAULT_KIND_NAN">
        <description>Sensor reads NaN (magnitude 0), +inf (magnitude &gt; 0) or -inf (&lt; 0).</description>
      </entry>
      <entry value="6" name="AIRSHIP_FAULT_KIND_SPIKE">
        <description>Magnitude added for one frame (or for the duration if one is given).</description>
      </entry>
      <entry value="7" name="AIRSHIP_FAULT_KIND_STUCK_CLOSED">
        <description>Valve stays closed.</description>
      </entry>
      <entry value="8" name="AIRSHIP_FAULT_KIND_STUCK_OPEN">
        <description>Valve stays fully open.</description>
      </entry>
      <entry value="9" name="AIRSHIP_FAULT_KIND_STUCK_PARTIAL">
        <description>Valve stays at opening magnitude (0..1).</description>
      </entry>
      <entry value="10" name="AIRSHIP_FAULT_KIND_LOST">
        <description>Thrust lost (0 N).</description>
      </entry>
      <entry value="11" name="AIRSHIP_FAULT_KIND_CAPPED">
        <description>Thrust capped at magnitude N.</description>
      </entry>
      <entry value="12" name="AIRSHIP_FAULT_KIND_LEAK">
        <description>Mass leaks out at magnitude kg/s.</description>
      </entry>
      <entry value="13" name="AIRSHIP_FAULT_KIND_LOSS">
        <description>HIL frames lost with probability magnitude per frame; the plant runs on with the held actuators.</description>
      </entry>
      <entry value="14" name="AIRSHIP_FAULT_KIND_DELAY">
        <description>HIL frames delivered magnitude seconds late.</description>
      </entry>
      <entry value="15" name="AIRSHIP_FAULT_KIND_TIME_OFFSET">
        <description>HIL time_usec shifted by magnitude seconds.</description>
      </entry>
      <entry value="16" name="AIRSHIP_FAULT_KIND_SEQ_JUMP">
        <description>HIL frame_seq shifted by magnitude frames.</description>
      </entry>
    </enum>
    <enum name="AIRSHIP_FAULT_ACTION">
      <description>What an AIRSHIP_FAULT request does.</description>
      <entry value="0" name="AIRSHIP_FAULT_ACTION_INJECT">
        <description>Add a fault.</description>
      </entry>
      <entry value="1" name="AIRSHIP_FAULT_ACTION_CLEAR">
        <description>End a fault by id (0 = all faults).</description>
      </entry>
      <entry value="2" name="AIRSHIP_FAULT_ACTION_LIST">
        <description>Report the active and pending faults (STATUSTEXT).</description>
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
      <entry value="52502" name="MAV_CMD_AIRSHIP_FAULT" hasLocation="false" isDestination="false">
        <description>Inject, clear or list a plant fault (failure injection, as SIM_* failures in ArduPilot). The vehicle forwards the request to the plant over the HIL link as AIRSHIP_FAULT; A request outside the limits of mavlink_dialect/faults.py is DENIED with the reason in STATUSTEXT and not forwarded; ACCEPTED means forwarded, the plant reports the outcome with STATUSTEXT ("plant: ...").</description>
        <param index="1" label="Action" enum="AIRSHIP_FAULT_ACTION">Inject, clear or list.</param>
        <param index="2" label="Target" enum="AIRSHIP_FAULT_TARGET">Inject: what the fault acts on. Clear: fault id, 0 = all.</param>
        <param index="3" label="Kind" enum="AIRSHIP_FAULT_KIND">Kind of fault (inject).</param>
        <param index="4" label="Magnitude">In the target's unit (see AIRSHIP_FAULT_KIND).</param>
        <param index="5" label="Duration" units="s" minValue="0">0 = until cleared.</param>
        <param index="6" label="Start delay" units="s" minValue="0">Onset after this much simulated time from now.</param>
        <param index="7" label="Onset altitude" units="m">0 = none; otherwise the fault starts when the true altitude first reaches it.</param>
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
    <message id="52503" name="AIRSHIP_FAULT">
      <description>Flight computer to plant: a fault-injection request from the ground station (MAV_CMD_AIRSHIP_FAULT), forwarded over the HIL link. The plant answers with STATUSTEXT.</description>
      <field type="uint8_t" name="action" enum="AIRSHIP_FAULT_ACTION">Inject, clear or list.</field>
      <field type="uint8_t" name="target" enum="AIRSHIP_FAULT_TARGET">What the fault acts on (inject).</field>
      <field type="uint8_t" name="kind" enum="AIRSHIP_FAULT_KIND">Kind of fault (inject).</field>
      <field type="uint16_t" name="fault_id">Fault to clear, 0 = all.</field>
      <field type="float" name="magnitude">In the target's unit.</field>
      <field type="float" name="duration_s" units="s">0 = until cleared.</field>
      <field type="float" name="start_delay_s" units="s">Onset after this much simulated time.</field>
      <field type="float" name="at_altitude_m" units="m">Onset altitude, NaN = none.</field>
    </message>
  </messages>
</mavlink>
