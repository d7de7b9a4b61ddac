"""The plant side of an acceptance run: a paced lockstep driver (the checks of the HIL boundary that use it
are in :mod:`plant.hilcheck.boundary`).

The driver wraps :class:`plant.hil.HilBridge` (the same frames a plant process sends) around a queue,
so that it decides when each frame goes out: at ``rate_hz`` like hardware in real time, or as soon as
the answer is in (rate 0). It can also lose, duplicate, replay and reset frames on purpose. The
firmware's contract is the one in ``firmware_sim/hil_link.py``: one HIL_ACTUATOR_CONTROLS per frame,
stamped with the frame's time_usec; a duplicate answered again, a stale frame dropped, a reset
(RESET flag, frame 0) followed.
"""

from __future__ import annotations

import dataclasses
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable

from mavlink_dialect import mavlink

_ACT = mavlink.MAVLink_hil_actuator_controls_message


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
        self.bytes_out = self.bytes_in = 0  # everything on the link, heartbeats and re-sends included
        self.frame_bytes_out = self.answer_bytes_in = 0  # frames sent by flush / HIL_ACTUATOR_CONTROLS only
        self.last_sent_s: float | None = None  # when the last frame went out
        self._missed: list[Answer] = []  # answers of another time_usec during the last unsuccessful wait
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
            before = self.bytes_out
            self.link.send_many(frame)
            t_us = getattr(frame[-1], "time_usec", None)
            if t_us is not None:
                self.frames_sent += 1
                self.frame_bytes_out += self.bytes_out - before
                self._sent_at[t_us] = self.last_sent_s = self.clock()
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
        """A frame again, as it was (a re-send or a replay): not counted as a frame sent."""
        self.link.send_many(frame)
        self.last_sent_s = self.clock()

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
                self.answer_bytes_in += len(m.get_msgbuf())
                self._inbox.append(a)
            elif m.get_type() == "HEARTBEAT":
                self.firmware_heard = True
        got, self._inbox = self._inbox, []
        return got

    def await_answer(self, time_us: int, timeout_s: float | None = None) -> Answer | None:
        deadline = self.clock() + (self.answer_timeout_s if timeout_s is None else timeout_s)
        others: list[Answer] = []
        while True:
            remaining = deadline - self.clock()
            got = self.receive(min(max(remaining, 0.0), 0.05))
            for i, a in enumerate(got):
                if a.time_usec == time_us:
                    self.last_answer = a
                    self._inbox = got[i + 1:]  # answers behind it in the same read wait for the next call
                    return a
                self.unexpected.append(a)
                others.append(a)
            if remaining <= 0:
                self._missed = others
                return None

    def missed(self, what: str) -> str:
        """Why the last wait for ``what`` (e.g. "frame 0") failed: no answer, or answers of another time."""
        stamps = sorted({a.time_usec for a in self._missed})
        if not stamps:
            return f"{what} not answered within {self.answer_timeout_s:g} s"
        shown = ", ".join(str(t) for t in stamps[:3]) + (" …" if len(stamps) > 3 else "")
        return (f"{what} answered only with the wrong time_usec ({shown}) within {self.answer_timeout_s:g} s: "
                "an answer must carry its frame's time_usec")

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
                return self.missed(f"frame at t = {t_next / 1e6:.1f} s")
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
