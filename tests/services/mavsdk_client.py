"""MAVSDK-Python client run as its own process by test_interop_mavsdk (the ctypes library
cannot hang the test runner). Prints one JSON line with what it saw."""

import json
import sys
import time


def main(port: int) -> int:
    from mavsdk import ComponentType, Configuration, Mavsdk
    from mavsdk.plugins.action import Action
    from mavsdk.plugins.param import Param

    out = {}
    sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    out["connection"] = str(sdk.add_any_connection(f"udpin://127.0.0.1:{port}"))
    system = sdk.first_autopilot(timeout_s=20)
    out["found"] = system is not None
    param = Param(system)
    allp = param.get_all_params()
    out["float_params"] = {p.name: p.value for p in allp.float_params}
    out["int_params"] = {p.name: p.value for p in allp.int_params}
    param.set_param_float("DP_REF_PA", 360.0)
    out["dp_ref_after_set"] = param.get_param_float("DP_REF_PA")
    # The vehicle's pre-arm check wants a GCS heartbeat; MAVSDK sends its first one about
    # a second after discovery, so a denial right after connecting is retried like a user would.
    action = Action(system)
    for attempt in range(5):
        try:
            action.arm()
            out["armed"] = True
            break
        except Exception as exc:  # ActionError
            out.setdefault("arm_denials", []).append(str(exc))
            time.sleep(1.0)
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(int(sys.argv[1])))
