"""The checks of the HIL boundary, run through :class:`plant.hilcheck.lockstep.Lockstep`.

The contract is docs/contracts.md#hil-firmware-to-plant: one HIL_ACTUATOR_CONTROLS per frame, stamped with the
frame's time_usec, controls[0..1] in 0–1, controls[2..15] 0, mode 0 or SAFETY_ARMED, flags LOCKSTEP; a
duplicate answered again with the same answer, a stale frame dropped, a reset (RESET flag, frame 0)
followed.
"""

from __future__ import annotations

import math
import statistics

from mavlink_dialect import mavlink

from plant.hilcheck.lockstep import Answer, Lockstep
from plant.hilcheck.report import Report

_LOCKSTEP = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
_MODES = (0, mavlink.MAV_MODE_FLAG_SAFETY_ARMED)  # SAFETY_ARMED out of IDLE, else 0
_RESET = mavlink.ENVELOPE_SENSOR_FLAGS_RESET
#: Unpaced, a firmware may pace itself at real time and answer about one frame period after each frame:
#: each answer may then run this share of a period late, the sum of all only this once.
_PACING_JITTER = 0.5


def _n(k: int, word: str) -> str:
    return f"{k} {word}" + ("" if k == 1 else "s")


def contract_breaches(a: Answer) -> list[str]:
    """What in one answer breaks the firmware → plant table of the contract."""
    m = a.msg
    out = []
    if not all(math.isfinite(x) and 0.0 <= x <= 1.0 for x in (a.valve_opening, a.thrust_frac)):
        out.append(f"valve {a.valve_opening}, thrust {a.thrust_frac} (finite, 0-1)")
    rest = list(m.controls[2:])
    if any(x != 0.0 for x in rest):  # NaN too
        out.append(f"controls[2..15] {rest[:3]}… (all 0)")
    if m.mode not in _MODES:
        out.append(f"mode {m.mode} (0 or SAFETY_ARMED {_MODES[1]})")
    if a.flags != _LOCKSTEP:
        out.append(f"flags {a.flags} (LOCKSTEP {_LOCKSTEP})")
    return out


def _same_answer(a: Answer, b: Answer) -> bool:
    """Bit for bit the same answer (a NaN equals a NaN: a repeated NaN is the same answer again)."""
    def same(x, y):
        return x == y or (math.isnan(x) and math.isnan(y))
    return (a.msg.mode, a.flags) == (b.msg.mode, b.flags) and all(
        same(x, y) for x, y in zip(a.msg.controls, b.msg.controls))


def check_handshake(d: Lockstep, r: Report, url: str, wait_s: float) -> bool:
    if not d.wait_firmware(wait_s):
        r.add("handshake", False, f"the firmware sent nothing on {url} within {wait_s:g} s")
        return False
    a = d.start()
    if a is None:
        r.add("handshake", False, d.missed("frame 0"))
        return False
    lock = bool(a.flags & _LOCKSTEP)
    r.add("handshake", lock, f"frame 0 answered in {1e3 * a.latency_s:.1f} ms"
          + ("" if lock else f"; HIL_ACTUATOR_CONTROLS.flags {a.flags} lacks LOCKSTEP"))
    return lock


def judge_latency(lat: list[float], budget_s: float, self_paced: bool) -> tuple[bool, str]:
    """Answer latencies against the budget: each within it, or, when ``self_paced`` (unpaced run, the budget
    the frame period), each within it plus the pacing jitter and all of them within the budget on average
    (with that jitter once): a firmware that paces itself at real time answers about one period after each
    frame, one that is slower than real time falls behind."""
    if not self_paced:
        late = sum(x > budget_s for x in lat)
        return late == 0, f"budget {1e3 * budget_s:.0f} ms" + (f", {late} late" if late else "")
    each = budget_s * (1.0 + _PACING_JITTER)
    late = sum(x > each for x in lat)
    behind = sum(lat) - (len(lat) * budget_s + _PACING_JITTER * budget_s)
    ok = late == 0 and behind <= 0
    return ok, (f"budget {1e3 * each:.0f} ms each and {1e3 * budget_s:.0f} ms on average (real-time pace)"
                + (f", {late} late" if late else "")
                + (f", mean {1e3 * sum(lat) / len(lat):.1f} ms: slower than real time" if behind > 0 else ""))


def check_frames(d: Lockstep, r: Report, n: int, budget_s: float, self_paced: bool = False) -> None:
    """n frames: one answer each that keeps the contract, no extras; then the answer latency against the
    budget."""
    bad: list[tuple[Answer, list[str]]] = []
    before = len(d.unexpected)
    lat: list[float] = []
    times: set[int] = set()

    def seen(a: Answer) -> None:
        lat.append(a.latency_s)
        times.add(a.time_usec)
        if why := contract_breaches(a):
            bad.append((a, why))

    why = d.run(n, seen)
    extra = d.unexpected[before:] + d.listen(0.3)
    ok = not why and not bad and not extra
    detail = f"{len(lat)}/{n} frames answered" + ("" if extra else " once")
    if why:
        detail += f"; {why}"
    if bad:
        a, what = bad[0]
        detail += f"; {_n(len(bad), 'answer')} outside the contract (first, t = {a.time_usec} us: {'; '.join(what)})"
    if extra:
        twice = sorted({x.time_usec for x in extra if x.time_usec in times})
        other = [x for x in extra if x.time_usec not in times]
        parts = ([f"{_n(len(twice), 'frame')} answered more than once, first t = {twice[0]} us"] if twice else []) + (
            [f"{len(other)} for no frame of this check, first for t = {other[0].time_usec} us"] if other else [])
        detail += f"; {_n(len(extra), 'extra answer')} ({'; '.join(parts)})"
    r.add("frames", ok, detail)
    if not lat:
        r.add("timing", False, "no answers to time")
        return
    ok, budget = judge_latency(lat, budget_s, self_paced)
    lat.sort()
    p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
    r.figures.update(latency_median_ms=1e3 * statistics.median(lat), latency_p99_ms=1e3 * p99,
                     latency_max_ms=1e3 * lat[-1])
    r.add("timing", ok, f"answer latency median {1e3 * statistics.median(lat):.1f} ms, p99 {1e3 * p99:.1f} ms, "
          f"max {1e3 * lat[-1]:.1f} ms; {budget}")


def check_loss(d: Lockstep, r: Report) -> None:
    a = d.last_answer
    lost_t = d.bridge.time_us + d.bridge.dt_us
    nxt = d.step(a, skip=1)
    stray = [x for x in d.unexpected if x.time_usec == lost_t]
    if nxt is None:
        r.add("loss", False, f"after one lost frame: {d.missed(f'the next (t = {d.bridge.time_us} us)')}")
    else:
        r.add("loss", not stray, "one frame lost: the next answered, lockstep goes on"
              + (" (but the lost frame was answered)" if stray else ""))


def _quiet_s(a: Answer) -> float:
    return max(0.3, 3 * a.latency_s)


def check_duplicate(d: Lockstep, r: Report) -> None:
    a = d.step(d.last_answer)
    if a is None:
        r.add("duplicate", False, d.missed("the frame before the duplicate"))
        return
    # Answers still coming for the frame before it is re-sent are no answer to the re-send.
    early = [x for x in d.listen(_quiet_s(a)) if x.time_usec == a.time_usec]
    if early:
        r.add("duplicate", False, f"the frame was answered {1 + len(early)} times before it was re-sent")
        return
    d.send_raw(d.last_frame)  # the same frame again, as a plant that lost the answer re-sends it
    got = d.listen(_quiet_s(a))
    again = [x for x in got if x.time_usec == a.time_usec]
    other = sorted({x.time_usec for x in got if x.time_usec != a.time_usec})
    problems = []
    if len(again) != 1:
        problems.append(f"a re-sent frame got {_n(len(again), 'answer')} (expected 1)")
    if again and not all(_same_answer(x, a) for x in again):
        x = next(x for x in again if not _same_answer(x, a))
        problems.append(f"answered differently (valve {x.valve_opening}, thrust {x.thrust_frac}, mode {x.msg.mode}; "
                        f"first answer valve {a.valve_opening}, thrust {a.thrust_frac}, mode {a.msg.mode})")
    if other:
        problems.append(f"answers with another time_usec after the re-send ({other[0]})")
    r.add("duplicate", not problems, "; ".join(problems) or "a re-sent frame got the same answer again, once")


def check_stale(d: Lockstep, r: Report) -> None:
    """An older frame replayed after the current one is answered: nothing may answer it, whatever its stamp.
    The replayed frame is an ordinary one: frame 0 after a start or reset carries RESET, which is a reset."""
    a = d.last_answer
    for _ in range(3):
        a = d.step(a)
        if a is None:
            r.add("stale", False, d.missed("a frame before the replay"))
            return
        if d.prev_frame is not None and not d.prev_frame[-1].flags & _RESET:
            break
    old_t = d.prev_frame[-1].time_usec
    d.listen(_quiet_s(a))  # late answers to the current frame are no answer to the replay
    d.send_raw(d.prev_frame)  # an older frame arriving late (reordered)
    answered = d.listen(_quiet_s(a))
    nxt = d.step(a)
    problems = []
    if answered:
        x = answered[0]
        problems.append(f"an older frame (t = {old_t} us) was answered (HIL_ACTUATOR_CONTROLS time_usec {x.time_usec})")
    if nxt is None:
        problems.append(f"then {d.missed('the next frame')}")
    r.add("stale", not problems, "; ".join(problems) or "an older frame was ignored, lockstep goes on")


def check_reset(d: Lockstep, r: Report) -> None:
    d.plant.plant = d.new_plant()
    d.bridge.reset(d.plant)
    d.flush()
    a = d.await_answer(0)
    if a is None:
        r.add("reset", False, d.missed("frame 0 after a plant reset (RESET flag)"))
        return
    why = d.run(5)
    r.add("reset", not why, "frame 0 with RESET answered, lockstep goes on from t = 0" + (f"; {why}" if why else ""))


def check_dp_step(d: Lockstep, r: Report, step_pa: float, step_s: float, threshold: float = 0.02) -> None:
    """ΔP measured +step_pa for step_s: the exhaust valve must open; once the step ends it must close again
    and stay closed (at least the last quarter of the window: one closed frame is no response)."""
    frames = max(1, int(round(step_s / d.bridge.dt_s)))
    hold = max(1, frames // 4)
    valves: list[float] = []
    why = d.run(frames, lambda a: valves.append(a.valve_opening))  # settle, unbiased
    base = max(valves[-hold:], default=0.0)
    d.plant.dp_bias_pa = step_pa
    step: list[float] = []
    why = why or d.run(frames, lambda a: step.append(a.valve_opening))
    d.plant.dp_bias_pa = 0.0
    after: list[float] = []
    why = why or d.run(frames, lambda a: after.append(a.valve_opening))
    if why:
        r.add("dp-step", False, why)
        return
    closed = [not v > base + threshold for v in after]  # NaN is not closed
    opened_at = next((i for i, v in enumerate(step) if v > base + threshold), None)
    # The start of the closed stretch that lasts to the end of the window.
    closed_at = next((i for i in range(len(after)) if all(closed[i:])), None)
    held = closed_at is not None and len(after) - closed_at >= hold
    dt = d.bridge.dt_s
    if closed_at is None:
        how = " (did not close)" if not any(closed) else \
            f" (closed at {(closed.index(True) + 1) * dt:.1f} s but opened again)"
    elif not held:
        how = f" (closed only for the last {_n(len(after) - closed_at, 'frame')}: not held)"
    else:
        how = f", back after {(closed_at + 1) * dt:.1f} s and held"
    detail = (f"+{step_pa:g} Pa: valve {base:.3f} -> max {max(step):.3f}"
              + (f" after {(opened_at + 1) * dt:.1f} s" if opened_at is not None else " (did not open)")
              + f"; step removed: valve {after[-1]:.3f}" + how)
    r.add("dp-step", opened_at is not None and held, detail)
