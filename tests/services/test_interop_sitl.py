"""The services inside the real airship-sitl process, from a raw pymavlink ground
station: full parameter list, mission upload validated by the real Vehicle, arm + takeoff,
MISSION_ITEM_REACHED in lockstep, and --signing-key through the CLI."""

import socket
import time

from firmware_sim.params import PARAM_DEFS
from mavlink_dialect import mavlink as M
from sitl_proc import sitl


class RawGcs:
    def __init__(self, key=None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        if key is not None:
            self.mav.signing.secret_key = key
            self.mav.signing.sign_outgoing = True
            self.mav.signing.timestamp = int((time.time() - 1_420_070_400) * 1e5)
        self.peer = None
        self.inbox = []
        self.last_hb = 0.0

    @property
    def port(self):
        return self.sock.getsockname()[1]

    def send(self, msg):
        self.sock.sendto(msg.pack(self.mav), self.peer)

    def pump(self):
        try:
            data, self.peer = self.sock.recvfrom(65535)
        except socket.timeout:
            data = b""
        for m in self.mav.parse_buffer(data) or []:
            if m.get_type() != "BAD_DATA":
                self.inbox.append(m)
        if self.peer and time.monotonic() - self.last_hb > 0.5:
            self.last_hb = time.monotonic()
            self.send(self.mav.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 4))

    def wait(self, mtype, timeout_s=10.0, pred=lambda m: True):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for i, m in enumerate(self.inbox):
                if m.get_type() == mtype and pred(m):
                    return self.inbox.pop(i)
            self.inbox = self.inbox[-200:]
            self.pump()
        raise AssertionError(f"no {mtype} within {timeout_s} s")

    def command(self, cmd, *p):
        p = list(p) + [0.0] * (7 - len(p))
        self.send(self.mav.command_long_encode(1, 1, cmd, 0, *p))
        return self.wait("COMMAND_ACK", pred=lambda m: m.command == cmd).result

    def upload(self, pairs):
        items = []
        for v, alt in pairs:
            items.append((M.MAV_FRAME_MISSION, M.MAV_CMD_DO_CHANGE_SPEED, 2.0, v, 0.0))
            items.append((M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT, 0.0, 0.0, alt))
        self.send(self.mav.mission_count_encode(1, 1, len(items), 0))
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            self.pump()
            for m in list(self.inbox):
                if m.get_type() == "MISSION_REQUEST_INT":
                    self.inbox.remove(m)
                    f, c, p1, p2, z = items[m.seq]
                    self.send(self.mav.mission_item_int_encode(1, 1, m.seq, f, c, 0, 1, p1, p2, 0, 0, 0, 0, z, 0))
                elif m.get_type() == "MISSION_ACK":
                    self.inbox.remove(m)
                    return m.type
        raise AssertionError("no MISSION_ACK")

    def close(self):
        self.sock.close()


def test_params_mission_takeoff_reached(tmp_path):
    g = RawGcs()
    try:
        with sitl(tmp_path, g.port):
            assert g.wait("HEARTBEAT", 20).type == M.MAV_TYPE_AIRSHIP
            g.send(g.mav.param_request_list_encode(1, 1))
            seen = {}
            while len(seen) < len(PARAM_DEFS):
                m = g.wait("PARAM_VALUE", 5)
                seen[m.param_index] = (m.param_id, m.param_count)
            assert [seen[i][0] for i in range(len(PARAM_DEFS))] == [d.name for d in PARAM_DEFS]
            assert {c for _, c in seen.values()} == {len(PARAM_DEFS)}
            assert g.upload([(0.5, 7000.0), (1.0, 5000.0)]) == M.MAV_MISSION_INVALID_PARAM7
            assert g.upload([(0.8, 60.0), (1.0, 300.0)]) == M.MAV_MISSION_ACCEPTED
            assert g.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
            assert g.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 300) == M.MAV_RESULT_ACCEPTED
            # lockstep free-runs in flight: the first segment top (item 1) comes within seconds
            assert g.wait("MISSION_ITEM_REACHED", 30).seq == 1
    finally:
        g.close()


def test_signing_key_from_cli(tmp_path):
    key = bytes(range(65, 97))  # 32 printable bytes
    (tmp_path / "key.bin").write_bytes(key)
    unsigned, signed = RawGcs(), RawGcs(key)
    try:
        with sitl(tmp_path, signed.port, "--signing-key", str(tmp_path / "key.bin")):
            signed.wait("HEARTBEAT", 20)
            assert signed.mav.signing.goodsig_count > 0
            assert signed.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
            unsigned.peer = signed.peer  # a second, unsigned sender to the same vehicle socket
            unsigned.send(unsigned.mav.command_long_encode(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0))
            time.sleep(0.5)
            signed.inbox.clear()
            hb = signed.wait("HEARTBEAT", 5)
            assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED  # the unsigned disarm was dropped
    finally:
        unsigned.close()
        signed.close()
