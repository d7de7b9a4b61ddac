"""Mission phases as an explicit state machine.

Values and names are the dialect's AIRSHIP_PHASE (:class:`mavlink_dialect.contract.Phase`),
held here as plain ints because they are compared every tick. Only the transitions listed in
:data:`TRANSITIONS` exist; :meth:`PhaseMachine.go` refuses any other, so a
command can never put the vehicle into a phase it cannot reach.

    IDLE --arm--> ARMED --takeoff--> ASCENT --(top - h_d)--> DECELERATION --(ceiling)--> HOLD
    ARMED --disarm--> IDLE;  ASCENT/DECELERATION --hold--> HOLD --takeoff--> ASCENT (resume)
    ARMED/ASCENT/DECELERATION/HOLD --abort or empty ballonet--> ABORT
    HOLD/ABORT --disarm (on the ground)--> IDLE
"""

from __future__ import annotations

from typing import Callable

from mavlink_dialect.contract import Phase

IDLE, ARMED, ASCENT, DECELERATION, HOLD, ABORT = (Phase[n].value for n in
                                                  ("IDLE", "ARMED", "ASCENT", "DECELERATION", "HOLD", "ABORT"))
#: names indexed by value
NAMES = tuple(Phase(i).name for i in range(len(Phase)))
FLYING = frozenset((ASCENT, DECELERATION, HOLD))
#: below this altitude above the launch site the vehicle counts as on the ground
ON_GROUND_M = 2.0
#: phases in which the FCS commands thrust. The ECS holds ΔP in every phase: the envelope is
#: protected whether or not the thrusters are armed (on the ground in the sun the gas warms).
THRUST_ACTIVE = FLYING

TRANSITIONS: dict[int, frozenset[int]] = {
    IDLE: frozenset((ARMED,)),
    ARMED: frozenset((IDLE, ASCENT, ABORT)),
    ASCENT: frozenset((DECELERATION, HOLD, ABORT)),
    DECELERATION: frozenset((HOLD, ABORT)),
    HOLD: frozenset((ASCENT, ABORT, IDLE)),
    ABORT: frozenset((IDLE,)),
}


class PhaseMachine:
    def __init__(self, on_change: Callable[[int, int, str], None] | None = None):
        self.phase = IDLE
        self.on_change = on_change

    def can(self, new: int) -> bool:
        return new in TRANSITIONS[self.phase]

    def go(self, new: int, why: str = "") -> tuple[bool, str]:
        if new == self.phase:
            return True, ""
        if not self.can(new):
            return False, f"{NAMES[self.phase]} -> {NAMES[new]} not allowed"
        old, self.phase = self.phase, new
        if self.on_change is not None:
            self.on_change(old, new, why)
        return True, ""
