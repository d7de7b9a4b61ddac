"""The plant side of an acceptance run: a paced lockstep driver and the checks of the HIL boundary.

The driver wraps :class:`plant.hil.HilBridge` (the same frames a plant process sends) around a queue,
so that it decides when each frame goes out: at ``rate_hz`` like hardware in real time, or as soon as
the answer is in (rate 0). It can also lose, duplicate, replay and reset frames on purpose. The
firmware's contract is the one in ``firmware_sim/hil_link.py``: one HIL_ACTUATOR_CONTROLS per frame,
stamped with the frame's time_usec; a duplicate answered again, a stale frame dropped, a reset
(RESET flag, frame 0) followed.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable

from mavlink_dialect import mavlink

from plant.hilcheck.report import Report

_ACT = mavlink.MAVLink_hil_actuator_controls_message
_LOCKSTEP = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP


@dataclass(frozen=True)
class Answer:
    time_usec: int
    valve_opening: float  # controls[0]
    thrust_frac: float  # controls[1]
    flags: int
    latency_s: float  # from the frame's write to the answer's arrival
    msg: object  # the HIL_ACTUATOR_CONTROLS itself (the bridge steps the plant on it)


class _FrameQueue:
    """Stands in for the link inside HilBridge: frames wait here until the driver sends them."""

    def __init__(self):
        self.frames: list[list] = []

    def send_many(self, msgs) -> None:
        self.frames.append(list(msgs))

    def send(self, msg) -> None:
        self.frames.append([msg])


class BiasedPlant:
    """The plant with a bias on its measured ΔP: the pressure loop sees a step, the physics does not."""

    def __init__(self, plant):
        self.plant = plant
        self.dp_bias_pa = 0.0

    def sensors(self):
        s = self.plant.sensors()
        return dataclasses.replace(s, dp_pa=s.dp_pa + self.dp_bias_pa) if self.dp_bias_pa else s

    def __getattr__(self, name):
        return getattr(self.plant, name)


class Lockstep:
    """Sends plant frames on ``link`` and collects the firmware's answers."""

    def __init__(self, link, new_plant: Callable[[], object], make_bridge: Callable, clock: Callable[[], float],
                 sleep: Callable[[float], None], *, rate_hz: float, answer_timeout_s: float):
        self.link, self.clock, self.sleep = link, clock, sleep
        self.new_plant = new_plant
        self.queue = _FrameQueue()
        self.plant = BiasedPlant(new_plant())
        self.bridge = make_bridge(self.plant, self.queue)
        self.period_s = 1.0 / rate_hz if rate_hz > 0 else 0.0
        self.answer_timeout_s = answer_timeout_s
        self.answers: list[Answer] = []
        self.unexpected: list[Answer] = []  # answers for a frame not waited for (extra or unknown time)
        self.last_answer: Answer | None = None
        self.frames_sent = 0
        self.bytes_out = self.bytes_in = 0
        self.firmware_heard = False
        self._sent_at: dict[int, float] = {}
        self._inbox: list[Answer] = []  # received, not yet consumed by a wait
        self._next_send_s: float | None = None
        self.prev_frame: list | None = None
        self.last_frame: list | None = None
        link.on_bytes = self._count

    def _count(self, buf: bytes, direction: str) -> None:
        if direction == "out":
            self.bytes_out += len(buf)
        else:
            self.bytes_in += len(buf)

    # ----------------------------------------------------------------- frames out
    def flush(self, paced: bool = True) -> None:
        """Write the queued frames, one write each (one datagram on UDP), at the frame rate."""
        for frame in self.queue.frames:
            if paced:
                self._pace()
            self.link.send_many(frame)
            t_us = getattr(frame[-1], "time_usec", None)
            if t_us is not None:
                self.frames_sent += 1
                self._sent_at[t_us] = self.clock()
                self.prev_frame, self.last_frame = self.last_frame, frame
        self.queue.frames.clear()

    def _pace(self) -> None:
        if not self.period_s:
            return
        now = self.clock()
        if self._next_send_s is None:
            self._next_send_s = now
        if now < self._next_send_s:
            self.sleep(self._next_send_s - now)
        # The next slot one period on, never a burst to catch up after a late answer.
        self._next_send_s = max(self._next_send_s + self.period_s, self.clock())

    def send_raw(self, frame: list) -> None:
        self.link.send_many(frame)

    # ----------------------------------------------------------------- answers in
    def receive(self, timeout_s: float) -> list[Answer]:
        """Answers arrived so far (first those left over by an earlier wait), in order."""
        msgs = self.link.recv(timeout_s) if not self._inbox else self.link.recv(0.0)
        now = self.clock()
        for m in msgs:
            if m.__class__ is _ACT:
                c = m.controls
                a = Answer(m.time_usec, c[0], c[1], m.flags, now - self._sent_at.get(m.time_usec, now), m)
                self.answers.append(a)
                self._inbox.append(a)
            elif m.get_type() == "HEARTBEAT":
                self.firmware_heard = True
        got, self._inbox = self._inbox, []
        return got

    def await_answer(self, time_us: int, timeout_s: float | None = None) -> Answer | None:
        deadline = self.clock() + (self.answer_timeout_s if timeout_s is None else timeout_s)
        while True:
            remaining = deadline - self.clock()
            got = self.receive(min(max(remaining, 0.0), 0.05))
            for i, a in enumerate(got):
                if a.time_usec == time_us:
                    self.last_answer = a
                    self._inbox = got[i + 1:]  # answers behind it in the same read wait for the next call
                    return a
                self.unexpected.append(a)
            if remaining <= 0:
                return None

    def listen(self, quiet_s: float) -> list[Answer]:
        """Every answer arriving within ``quiet_s`` (for checks that expect none, or one more)."""
        end = self.clock() + quiet_s
        got = self.receive(0.0)
        while (remaining := end - self.clock()) > 0:
            got += self.receive(min(remaining, 0.05))
        return got

    def wait_firmware(self, timeout_s: float) -> bool:
        """Until the firmware speaks; the plant's own HEARTBEATs tell a ``udpin`` firmware where it is."""
        deadline = self.clock() + timeout_s
        next_hb = 0.0
        while not self.firmware_heard and self.clock() < deadline:
            if self.clock() >= next_hb:
                self.bridge.send_heartbeat()
                self.flush(paced=False)
                next_hb = self.clock() + 0.5
            self.receive(0.05)
        return self.firmware_heard

    # ----------------------------------------------------------------- stepping
    def start(self) -> Answer | None:
        self.bridge.start()
        self.flush()
        return self.await_answer(self.bridge.time_us)

    def step(self, answer: Answer, skip: int = 0) -> Answer | None:
        """Step the plant on ``answer`` and send the next frame; ``skip`` frames in between are lost."""
        b = self.bridge
        b.handle([answer.msg])
        for _ in range(skip):
            self.queue.frames.clear()  # this frame never reaches the firmware
            m = answer.msg
            b.handle([_ACT(b.time_us, m.controls, m.mode, m.flags)])  # the plant keeps the last command
        self.flush()
        return self.await_answer(b.time_us)

    def run(self, n: int, on_answer: Callable[[Answer], None] | None = None) -> str:
        """``n`` lockstep frames from the last answer; '' or why it stopped."""
        a = self.last_answer
        for _ in range(n):
            if a is None:
                return "no answer to continue from"
            t_next = self.bridge.time_us + self.bridge.dt_us
            a = self.step(a)
            if a is None:
                return f"frame at t = {t_next / 1e6:.1f} s not answered within {self.answer_timeout_s:g} s"
            if on_answer is not None:
                on_answer(a)
        return ""

    @contextmanager
    def background(self, rate_hz: float):
        """Keep frames flowing (at least ``rate_hz``) in a thread, e.g. while the ground link is tested."""
        stop = threading.Event()
        failure: list[str] = []
        saved = self.period_s
        self.period_s = saved or 1.0 / rate_hz

        def loop():
            while not stop.is_set():
                why = self.run(1)
                if why:
                    failure.append(why)
                    return

        t = threading.Thread(target=loop, name="hil-check-frames", daemon=True)
        t.start()
        try:
            yield failure
        finally:
            stop.set()
            t.join(self.answer_timeout_s + 5.0)
            self.period_s = saved


# --------------------------------------------------------------------- the checks
def _finite_in_range(a: Answer) -> bool:
    return all(math.isfinite(x) and 0.0 <= x <= 1.0 for x in (a.valve_opening, a.thrust_frac))


def check_handshake(d: Lockstep, r: Report, url: str, wait_s: float) -> bool:
    if not d.wait_firmware(wait_s):
        r.add("handshake", False, f"the firmware sent nothing on {url} within {wait_s:g} s")
        return False
    a = d.start()
    if a is None:
        r.add("handshake", False, f"frame 0 not answered within {d.answer_timeout_s:g} s")
        return False
    lock = bool(a.flags & _LOCKSTEP)
    r.add("handshake", lock, f"frame 0 answered in {1e3 * a.latency_s:.1f} ms"
          + ("" if lock else f"; HIL_ACTUATOR_CONTROLS.flags {a.flags} lacks LOCKSTEP"))
    return lock


def check_frames(d: Lockstep, r: Report, n: int, budget_s: float) -> None:
    """n frames: one in-range answer each, no extras; then the answer latency against the budget."""
    bad: list[Answer] = []
    before = len(d.unexpected)
    lat: list[float] = []

    def seen(a: Answer) -> None:
        lat.append(a.latency_s)
        if not _finite_in_range(a):
            bad.append(a)

    why = d.run(n, seen)
    extra = d.unexpected[before:] + d.listen(0.3)
    ok = not why and not bad and not extra
    detail = f"{len(lat)}/{n} frames answered once"
    if why:
        detail += f"; {why}"
    if bad:
        detail += f"; {len(bad)} answers out of range or not finite (first: valve {bad[0].valve_opening}, thrust {bad[0].thrust_frac})"
    if extra:
        detail += f"; {len(extra)} extra answers (first for t = {extra[0].time_usec} us)"
    r.add("frames", ok, detail)
    if not lat:
        r.add("timing", False, "no answers to time")
        return
    lat.sort()
    p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
    late = sum(x > budget_s for x in lat)
    r.figures.update(latency_median_ms=1e3 * statistics.median(lat), latency_p99_ms=1e3 * p99,
                     latency_max_ms=1e3 * lat[-1])
    r.add("timing", late == 0, f"answer latency median {1e3 * statistics.median(lat):.1f} ms, p99 {1e3 * p99:.1f} ms, "
          f"max {1e3 * lat[-1]:.1f} ms; budget {1e3 * budget_s:.0f} ms" + (f", {late} late" if late else ""))


def check_loss(d: Lockstep, r: Report) -> None:
    a = d.last_answer
    lost_t = d.bridge.time_us + d.bridge.dt_us
    nxt = d.step(a, skip=1)
    stray = [x for x in d.unexpected if x.time_usec == lost_t]
    if nxt is None:
        r.add("loss", False, f"after one lost frame the next (t = {d.bridge.time_us} us) was not answered")
    else:
        r.add("loss", not stray, "one frame lost: the next answered, lockstep goes on"
              + (" (but the lost frame was answered)" if stray else ""))


def check_duplicate(d: Lockstep, r: Report) -> None:
    a = d.step(d.last_answer)
    if a is None:
        r.add("duplicate", False, "frame before the duplicate not answered")
        return
    d.send_raw(d.last_frame)  # the same frame again, as a plant that lost the answer re-sends it
    again = [x for x in d.listen(max(0.3, 3 * a.latency_s)) if x.time_usec == a.time_usec]
    same = bool(again) and all((x.valve_opening, x.thrust_frac) == (a.valve_opening, a.thrust_frac) for x in again)
    ok = len(again) == 1 and same
    r.add("duplicate", ok, "a re-sent frame got the same answer again" if ok else
          f"a re-sent frame got {len(again)} answers (expected 1){'' if same or not again else ', different values'}")


def check_stale(d: Lockstep, r: Report) -> None:
    a = d.step(d.last_answer)
    if a is None or d.prev_frame is None:
        r.add("stale", False, "no frame to replay")
        return
    old_t = d.prev_frame[-1].time_usec
    d.send_raw(d.prev_frame)  # an older frame arriving late (reordered)
    answered = [x for x in d.listen(max(0.3, 3 * a.latency_s)) if x.time_usec == old_t]
    nxt = d.step(a)
    r.add("stale", not answered and nxt is not None,
          "an older frame was ignored, lockstep goes on" if not answered else "an older frame was answered")


def check_reset(d: Lockstep, r: Report) -> None:
    d.plant.plant = d.new_plant()
    d.bridge.reset(d.plant)
    d.flush()
    a = d.await_answer(0)
    if a is None:
        r.add("reset", False, "frame 0 after a plant reset (RESET flag) not answered")
        return
    why = d.run(5)
    r.add("reset", not why, "frame 0 with RESET answered, lockstep goes on from t = 0" + (f"; {why}" if why else ""))


def check_dp_step(d: Lockstep, r: Report, step_pa: float, step_s: float, threshold: float = 0.02) -> None:
    """ΔP measured +step_pa for step_s: the exhaust valve must open; once the step ends it must close again."""
    frames = max(1, int(round(step_s / d.bridge.dt_s)))
    valves: list[float] = []
    why = d.run(frames, lambda a: valves.append(a.valve_opening))  # settle, unbiased
    base = max(valves[-max(1, frames // 4):], default=0.0)
    opened_at = closed_at = None
    d.plant.dp_bias_pa = step_pa
    step: list[float] = []
    why = why or d.run(frames, lambda a: step.append(a.valve_opening))
    d.plant.dp_bias_pa = 0.0
    after: list[float] = []
    why = why or d.run(frames, lambda a: after.append(a.valve_opening))
    if why:
        r.add("dp-step", False, why)
        return
    opened_at = next((i for i, v in enumerate(step) if v > base + threshold), None)
    closed_at = next((i for i, v in enumerate(after) if v <= base + threshold), None)
    dt = d.bridge.dt_s
    detail = (f"+{step_pa:g} Pa: valve {base:.3f} -> max {max(step):.3f}"
              + (f" after {(opened_at + 1) * dt:.1f} s" if opened_at is not None else " (did not open)")
              + f"; step removed: valve {after[-1]:.3f}"
              + (f", back after {(closed_at + 1) * dt:.1f} s" if closed_at is not None else " (did not close)"))
    r.add("dp-step", opened_at is not None and closed_at is not None, detail)
