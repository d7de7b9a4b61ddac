"""MAVSDK-Python mission_raw client run as its own process by test_interop_mavsdk. Prints one JSON line.

``set-current PORT``: download the mission, set_current_mission_item(1) (within the current segment), then
set_current_mission_item(3) (another segment: refused; MAVSDK then repeats its request on every
MISSION_CURRENT and never returns, so it is only started, and watched for a few seconds).
``uploads PORT N``: N uploads of 8 items, counting those that succeed.
"""

import json
import os
import sys
import threading
import time


def _items(k: int):
    from mavsdk.plugins.mission_raw import MissionItem

    items = []
    for i, (v, top) in enumerate(((1.0, 300.0 + k), (0.8, 600.0), (0.9, 900.0), (1.1, 1200.0))):
        items.append(MissionItem(2 * i, 2, 178, int(i == 0), 1, 2.0, v, -1.0, 0.0, 0, 0, 0.0, 0))
        items.append(MissionItem(2 * i + 1, 6, 16, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, top, 0))
    return items


def _connect(port: int):
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.mission_raw import MissionRaw

    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    sdk.add_any_connection(f"udpin://127.0.0.1:{port}")
    system = sdk.first_autopilot(timeout_s=30)
    if system is None:
        raise SystemExit("no autopilot")
    return sdk, MissionRaw(system)


def set_current(port: int, watch_s: float = 3.0) -> dict:
    sdk, mission = _connect(port)
    out = {"downloaded": len(mission.download_mission())}
    try:
        result = mission.set_current_mission_item(1)
        out["set_current_1"] = getattr(result, "name", str(result))
    except Exception as exc:
        out["set_current_1"] = str(exc)
    done = threading.Event()
    mission.set_current_mission_item_async(3, lambda result, _: done.set())
    t0 = time.monotonic()
    out["set_current_3_returned"] = done.wait(watch_s)
    out["watched_s"] = time.monotonic() - t0
    return out


def uploads(port: int, n: int) -> dict:
    sdk, mission = _connect(port)
    ok, fails = 0, []
    for k in range(n):
        try:
            mission.upload_mission(_items(k))
            ok += 1
        except Exception as exc:
            fails.append(str(exc).split(";")[0])
    return {"ok": ok, "n": n, "fails": fails}


if __name__ == "__main__":
    mode, port = sys.argv[1], int(sys.argv[2])
    res = set_current(port) if mode == "set-current" else uploads(port, int(sys.argv[3]))
    print(json.dumps(res), flush=True)
    os._exit(0)  # a set-current MAVSDK never finishes would keep its threads, and the process, alive
