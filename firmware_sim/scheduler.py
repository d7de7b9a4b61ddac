"""Fixed-rate tasks on an injected clock.

Each task has a period in integer µs of simulation time and runs when the
clock has reached its due time. A task that finds more than one period
elapsed since it was due has missed ticks: those are counted as overruns, per
task (``Task.overruns``) and in total (``Scheduler.overruns``) (in lockstep that
happens only when plant frames are coarser than the task period; in real time,
when the machine cannot keep up). Due times advance on a fixed grid, so a late
tick does not shift later ones.

``slack_us`` accepts a frame a hair early: plant timestamps are rounded to
µs, so the 10th frame of 0.1 s may read 999 999 µs.
"""

from __future__ import annotations

from typing import Callable


class Task:
    __slots__ = ("name", "period_us", "fn", "next_due_us", "runs", "overruns")

    def __init__(self, name: str, period_us: int, fn: Callable[[int], None]):
        self.name, self.period_us, self.fn = name, period_us, fn
        self.next_due_us = None
        self.runs = 0
        self.overruns = 0


class Scheduler:
    def __init__(self, slack_us: int = 1000):
        self.tasks: list[Task] = []
        self.slack_us = slack_us
        self.overruns = 0  # total over all tasks (kept as a plain int: read every frame)

    def add(self, name: str, rate_hz: float, fn: Callable[[int], None]) -> Task:
        if not rate_hz > 0:
            raise ValueError(f"task {name}: rate must be > 0")
        period_us = int(round(1e6 / rate_hz))
        if period_us < 1:  # due times are whole µs
            raise ValueError(f"task {name}: rate {rate_hz:g} Hz is above 1 MHz (a period under 1 µs)")
        task = Task(name, period_us, fn)
        self.tasks.append(task)
        return task

    def reset(self) -> None:
        """Time restarted (plant reset): due times re-anchor on the next frame."""
        for t in self.tasks:
            t.next_due_us = None

    def run_due(self, now_us: int) -> None:
        for t in self.tasks:
            due = t.next_due_us
            if due is None:
                due = now_us
            elif now_us + self.slack_us < due:
                continue
            late = now_us + self.slack_us - due
            missed = late // t.period_us
            if missed:
                t.overruns += missed
                self.overruns += missed
            t.next_due_us = due + (missed + 1) * t.period_us
            t.runs += 1
            t.fn(now_us)
