"""Ground-link test kit: a behaving double of the Vehicle API (docs/contracts.md#vehicle-api),
a raw-pymavlink ground station on a UDP loopback socket, and a harness that steps
the vehicle's GroundLink in sim time with a hand-driven clock."""

from __future__ import annotations

import contextlib
import dataclasses
import math
import socket
import threading
import time

from firmware_sim.mission import AscentProfile
from firmware_sim.params import default_table
from firmware_sim.services import GroundLink
from firmware_sim.clock import ManualClock, WallClock
from firmware_sim.vehicle import VehicleTelemetry
from mavlink_dialect import mavlink

M = mavlink
IDLE, ARMED, ASCENT, DECEL, HOLD, ABORT = range(6)
NAMES = ("IDLE", "ARMED", "ASCENT", "DECELERATION", "HOLD", "ABORT")


class FakeVehicle:
    """Implements exactly the Vehicle API (docs/contracts.md#vehicle-api), with simple phase rules."""

    def __init__(self):
        self.params = default_table()
        self._phase = IDLE
        self._profile = AscentProfile.paper()
        self._listeners = []
        self.sensors_ok = True
        self.time_us = 0
        self.altitude_m = 0.0
        self.climb_ref = 0.0
        self.dp_target = None
        self.ceiling_m = None
        self.seq_current = 1
        self.seq_reached = -1
        self.film_map = None
        self.calls: list[tuple] = []

    # --- events / state
    def add_event_listener(self, fn):
        self._listeners.append(fn)

    def _go(self, new, why=""):
        old, self._phase = self._phase, new
        for fn in self._listeners:
            fn(5 if new != ABORT else 2, f"phase {NAMES[old]} -> {NAMES[new]}" + (f": {why}" if why else ""))
        return True, ""

    @property
    def phase(self):
        return self._phase

    @property
    def armed(self):
        return self._phase != IDLE

    @property
    def profile(self):
        return self._profile

    # --- commands
    def arm(self):
        self.calls.append(("arm",))
        if self._phase == ARMED:
            return True, ""
        if self._phase != IDLE:
            return False, f"cannot arm in {NAMES[self._phase]}"
        if not self.sensors_ok:
            return False, "pre-arm: sensors unhealthy"
        return self._go(ARMED, "armed")

    def disarm(self):
        self.calls.append(("disarm",))
        if self._phase in (ASCENT, DECEL, HOLD):
            return False, "cannot disarm in flight"
        return self._go(IDLE, "disarmed") if self._phase != IDLE else (True, "")

    def takeoff(self, ceiling_m=None):
        self.calls.append(("takeoff", ceiling_m))
        if ceiling_m is None or ceiling_m == 0 or (isinstance(ceiling_m, float) and math.isnan(ceiling_m)):
            ceiling_m = self.params.get("ASC_CEIL_M")
        if self._phase != ARMED:
            return False, f"takeoff needs ARMED (now {NAMES[self._phase]})"
        self.ceiling_m = ceiling_m
        return self._go(ASCENT, f"ceiling {ceiling_m:.0f} m")

    def set_climb_speed(self, v_mps):
        self.calls.append(("speed", v_mps))
        self.climb_ref = v_mps
        return True, ""

    def hold(self):
        self.calls.append(("hold",))
        if self._phase not in (ASCENT, DECEL, HOLD):
            return False, f"hold needs ASCENT (now {NAMES[self._phase]})"
        return self._go(HOLD, "hold on request") if self._phase != HOLD else (True, "")

    def set_dp_target(self, dp_pa, tau_s=0):
        self.calls.append(("dp", dp_pa, tau_s))
        self.dp_target = (dp_pa, tau_s)
        return True, ""

    def abort(self):
        self.calls.append(("abort",))
        if self._phase == IDLE:
            return False, "not armed"
        return self._go(ABORT, "abort commanded")

    def set_profile(self, profile):
        self.calls.append(("profile", profile))
        p = self.params.get
        ok, why = profile.validate(p("ASC_VMIN_MPS"), p("ASC_VMAX_MPS"), p("ASC_CEIL_MAX_M"))
        if not ok:
            return False, why
        if self._phase == DECEL:
            return False, "decelerating to the ceiling"
        self._profile = profile
        return True, ""

    def telemetry(self):
        rows, cols, ck = self.film_map if self.film_map else (0, 0, None)
        return VehicleTelemetry(
            time_us=self.time_us, phase=self._phase, armed=self.armed, alarms=0, altitude_m=self.altitude_m,
            climb_mps=0.4, climb_ref_mps=self.climb_ref, dp_pa=480.0, dp_ref_pa=500.0, p_in_pa=101805.0,
            p_atm_pa=101325.0, t_air_k=288.0, t_he_k=288.5, t_atm_k=288.15, film_t_min_k=280.0,
            film_t_mean_k=285.0, film_t_max_k=300.0, m_air_kg=840.9, m_air_rate_kgps=-0.01, valve_opening=0.1,
            thrust_n=250.0, thrust_max_n=1000.0, lat_deg=39.9, lon_deg=116.4, accel_up_mps2=0.0,
            sensors_healthy=self.sensors_ok, mission_seq_current=self.seq_current,
            mission_seq_reached=self.seq_reached, film_map_rows=rows, film_map_cols=cols, film_map_ck=ck,
            loop_overruns=0)


class Gcs:
    """A ground station made of a UDP socket and a pymavlink codec, nothing else."""

    def __init__(self, sysid=255, compid=190):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.mav = M.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.peer = None
        self.inbox: list = []
        self.sent_raw: list[bytes] = []

    @property
    def port(self):
        return self.sock.getsockname()[1]

    def send(self, msg):
        buf = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256  # as MAVLink.send numbers its frames (pack alone does not)
        self.send_raw(bytes(buf))
        return buf

    def send_raw(self, buf: bytes):
        assert self.peer is not None, "the vehicle has not spoken yet"
        self.sent_raw.append(buf)
        self.sock.sendto(buf, self.peer)

    def poll(self):
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except BlockingIOError:
                return
            self.peer = addr
            for m in self.mav.parse_buffer(data) or []:
                if m.get_type() != "BAD_DATA":
                    self.inbox.append(m)

    def take(self, mtype=None):
        """Remove and return received messages (of one type)."""
        keep, out = [], []
        for m in self.inbox:
            (out if mtype is None or m.get_type() == mtype else keep).append(m)
        self.inbox = keep
        return out

    def heartbeat(self):
        return self.send(self.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))

    def close(self):
        self.sock.close()


@dataclasses.dataclass
class Harness:
    vehicle: FakeVehicle
    link: GroundLink
    gcs: Gcs
    clock: ManualClock
    time_us: int = 0
    dt_us: int = 10_000  # 100 Hz firmware tick

    def step(self, n=1, wall_per_tick_s=None):
        for _ in range(n):
            self.time_us += self.dt_us
            self.vehicle.time_us = self.time_us
            self.clock.advance(self.dt_us * 1e-6 if wall_per_tick_s is None else wall_per_tick_s)
            self.link.service(self.time_us)
            self.gcs.poll()

    def wait_for(self, mtype, max_steps=300, pred=lambda m: True, **kw):
        for _ in range(max_steps):
            for i, m in enumerate(self.gcs.inbox):
                if m.get_type() == mtype and pred(m):
                    return self.gcs.inbox.pop(i)
            self.step(**kw)
        raise AssertionError(f"no {mtype} within {max_steps} ticks")

    def connect(self):
        """Let the vehicle speak first (udpout), then say hello so link_up is true."""
        self.wait_for("HEARTBEAT")
        self.gcs.heartbeat()
        self.step()
        assert self.link.link_up
        self.gcs.take()

    def command(self, cmd, *params, confirmation=0):
        p = list(params) + [0.0] * (7 - len(params))
        self.gcs.send(self.gcs.mav.command_long_encode(1, 1, cmd, confirmation, *p))

    def ack(self, cmd, max_steps=50):
        return self.wait_for("COMMAND_ACK", max_steps, pred=lambda m: m.command == cmd)


def make_harness(tmp_path=None, **kw) -> Harness:
    gcs = Gcs()
    vehicle = kw.pop("vehicle", None) or FakeVehicle()
    clock = ManualClock()
    link = GroundLink(f"udpout:127.0.0.1:{gcs.port}", vehicle, clock=clock, **kw)
    return Harness(vehicle, link, gcs, clock)


class VehicleThread:
    """Services the vehicle's GroundLink every 5 ms with sim time = wall time (like --speedup 1)."""

    def __init__(self, url):
        self.vehicle = FakeVehicle()
        self.gl = GroundLink(url, self.vehicle, clock=WallClock())
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)
        self._t.start()

    def _run(self):
        t0 = time.perf_counter()
        while not self._stop.wait(0.005):
            t_us = int((time.perf_counter() - t0) * 1e6)
            self.vehicle.time_us = t_us
            self.gl.service(t_us)

    def close(self):
        self._stop.set()
        self._t.join(5)
        self.gl.close()


@contextlib.contextmanager
def connected(h):
    """The harness connected to its vehicle; both ends closed afterwards."""
    try:
        h.connect()
        yield h
    finally:
        h.link.close()
        h.gcs.close()
