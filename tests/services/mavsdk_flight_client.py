"""MAVSDK-Python client run as its own process by test_interop_mavsdk: telemetry (flight mode,
in_air, health, armed, battery, home), mission_raw upload/download/start, hold() and
set_current_speed() against a real airship-sitl. Prints one JSON line with what it saw."""

import json
import sys
import time


def _poll(fn, pred, timeout_s=20.0):
    deadline = time.monotonic() + timeout_s
    value = fn()
    while not pred(value) and time.monotonic() < deadline:
        time.sleep(0.2)
        value = fn()
    return value


def _name(mode) -> str:
    return getattr(mode, "name", str(mode))


def main(port: int) -> int:
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.mission_raw import MissionItem, MissionRaw
    from mavsdk.plugins.telemetry import Telemetry

    out = {}
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    system = sdk.first_autopilot(timeout_s=20)
    out["found"] = system is not None
    tel, action, mission = Telemetry(system), Action(system), MissionRaw(system)
    out["mode_on_ground"] = _name(_poll(tel.flight_mode, lambda m: _name(m) != "UNKNOWN"))
    health = _poll(tel.health, lambda h: h.is_armable and h.is_home_position_ok)
    out["health"] = {k: v for k, v in vars(health).items()}
    out["health_all_ok"] = tel.health_all_ok()
    bat = _poll(tel.battery, lambda b: b.voltage_v != 65.535 and b.voltage_v < 65)  # UINT16_MAX in SYS_STATUS
    out["battery"] = [bat.voltage_v, bat.remaining_percent]
    home = _poll(tel.home, lambda h: h.latitude_deg == h.latitude_deg)
    out["home"] = [home.latitude_deg, home.longitude_deg]
    out["in_air_on_ground"] = tel.in_air()
    items = []
    for i, (v, top) in enumerate(((1.0, 300.0), (0.8, 600.0))):
        items.append(MissionItem(2 * i, 2, 178, int(i == 0), 1, 2.0, v, -1.0, 0.0, 0, 0, 0.0, 0))
        items.append(MissionItem(2 * i + 1, 6, 16, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, top, 0))
    mission.upload_mission(items)
    back = mission.download_mission()
    out["downloaded"] = [(it.command, it.param2, it.z) for it in back]
    for _ in range(5):  # the vehicle wants MAVSDK's first GCS heartbeat
        try:
            action.arm()
            break
        except Exception as exc:
            out.setdefault("arm_denials", []).append(str(exc))
            time.sleep(1.0)
    out["armed"] = _poll(tel.armed, bool, 10)
    mission.start_mission()
    out["mode_climbing"] = _name(_poll(tel.flight_mode, lambda m: _name(m) == "MISSION"))
    out["in_air_climbing"] = _poll(tel.in_air, bool)
    out["landed_state_climbing"] = _name(tel.landed_state())
    action.set_current_speed(0.9)
    out["speed_set"] = True
    action.hold()
    out["mode_after_hold"] = _name(_poll(tel.flight_mode, lambda m: _name(m) == "HOLD"))
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1])))
