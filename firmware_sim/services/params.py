"""PARAM protocol over the firmware's ParamTable, with persistence.

* PARAM_REQUEST_LIST: the whole table, paced at ``LIST_BUDGET`` PARAM_VALUEs per
  service call (a blast at 1000x lockstep would overrun UDP buffers), each with
  the right ``param_index`` / ``param_count``. A new request restarts the list.
* PARAM_REQUEST_READ: by name, or by index when ``param_index >= 0``.
* PARAM_SET: validated by ``ParamTable.set`` (range, integrality). A rejected
  value leaves the parameter unchanged; the reply is still PARAM_VALUE (with the
  current value) plus a STATUSTEXT saying why. A wrong ``param_type`` is
  rejected the same way. Unknown names get only a STATUSTEXT (there is no value
  to report).
* Every change is saved to ``param_file`` (atomically, .parm text format): at the end of
  the service call that made it, and at most once per ``SAVE_INTERVAL_S`` of the link's
  clock (a flood of PARAM_SETs must not spend the control loop rewriting the file);
  a set to the value already held saves nothing. ``close`` saves what is still due.
  The SITL application reads the file itself at boot, whatever links exist
  (:mod:`firmware_sim.param_file` gives the precedence); a link made on its own
  (``load_file=True``) reads it when it starts.

Wire encoding: every value goes out as MAV_PARAM_TYPE_REAL32 holding the number
itself (C cast; AUTOPILOT_VERSION advertises PARAM_FLOAT and PARAM_ENCODE_C_CAST).
Integer parameters are therefore whole numbers in a float: this avoids the
bytewise-vs-cast ambiguity that clients resolve differently for a GENERIC
autopilot. PARAM_SET may send REAL32 for any parameter, or an integer type for an
integer parameter.
"""

from __future__ import annotations

import logging
import math
import os
import struct
from pathlib import Path

from firmware_sim.param_file import apply_param_file
from mavlink_dialect import mavlink

M = mavlink
log = logging.getLogger(__name__)

LIST_BUDGET = 8
SAVE_INTERVAL_S = 0.5
_INT_TYPES = {
    M.MAV_PARAM_TYPE_UINT8, M.MAV_PARAM_TYPE_INT8, M.MAV_PARAM_TYPE_UINT16, M.MAV_PARAM_TYPE_INT16,
    M.MAV_PARAM_TYPE_UINT32, M.MAV_PARAM_TYPE_INT32,
}


def float32_decimal(x: float) -> float:
    """The shortest decimal that is the same float32: a GCS typing 0.02 sends
    0.0199999996; storing (and saving) 0.02 is what the user meant. Values that are
    not finite, or whose rounding leaves float32's range (near FLT_MAX), come back as they are."""
    if not math.isfinite(x):
        return x
    try:
        packed = struct.pack("<f", x)
        for digits in range(1, 10):
            y = float(f"{x:.{digits}g}")
            if struct.pack("<f", y) == packed:
                return y
    except OverflowError:  # e.g. FLT_MAX rounds to 3.402824e38, beyond float32
        pass
    return x


class ParamService:
    def __init__(self, gl, param_file: Path | None, load_file: bool = True):
        self.gl = gl
        self.table = gl.vehicle.params
        self.param_file = Path(param_file) if param_file is not None else None
        self.pending: list[int] = []  # indices whose PARAM_VALUE a list request still has to send
        self.dirty = False  # a change not saved yet (see save_due)
        self._saved_s = -math.inf  # the clock at the last save
        self._own_set: str | None = None
        if load_file and self.param_file is not None and self.param_file.exists():
            apply_param_file(self.table, self.param_file)  # ParamFileError: refused as a whole
            log.info("parameters loaded from %s", self.param_file)
        self.table.add_listener(self._changed)

    # --- helpers ----------------------------------------------------------------------
    def _defs(self):
        return list(self.table.defs)

    def value_msg(self, index: int):
        defs = self._defs()
        d = defs[index]
        return self.gl.mav.param_value_encode(
            d.name.encode("ascii"), float(self.table.get(d.name)), M.MAV_PARAM_TYPE_REAL32, len(defs), index
        )

    def _send_value(self, name: str) -> None:
        self.gl.send(self.value_msg(self.table.index(name)))

    def save_due(self, now_s: float, force: bool = False) -> None:
        """Save a pending change if SAVE_INTERVAL_S has passed since the last save (or ``force``)."""
        if self.dirty and (force or now_s - self._saved_s >= SAVE_INTERVAL_S):
            self.dirty = False
            self._saved_s = now_s
            self.save()

    def close(self) -> None:
        self.save_due(0.0, force=True)

    def save(self) -> None:
        if self.param_file is None:
            return
        tmp = self.param_file.with_name(self.param_file.name + ".tmp")
        try:
            self.table.save(tmp)
            os.replace(tmp, self.param_file)
        except OSError as exc:
            log.error("cannot save parameters to %s: %s", self.param_file, exc)
            self.gl.statustext(M.MAV_SEVERITY_ERROR, f"Param save failed: {exc.strerror or exc}")

    def _changed(self, name: str, value: float) -> None:
        # Every change is saved (the table calls this only when a value changed); changes made elsewhere
        # (another GCS link, the firmware) are announced too.
        self.dirty = self.param_file is not None
        if name == self._own_set:
            return
        try:
            self._send_value(name)
        except (KeyError, ValueError):
            return

    # --- protocol ---------------------------------------------------------------------
    def service(self) -> None:
        for _ in range(min(LIST_BUDGET, len(self.pending))):
            index = self.pending.pop(0)
            self.gl.send(self.value_msg(index))
        if self.dirty:
            self.save_due(self.gl.now_s)

    def handle(self, msg) -> None:
        if not self.gl.addressed_to_me(msg):
            return
        t = msg.get_type()
        if t == "PARAM_REQUEST_LIST":
            self.pending = list(range(len(self._defs())))
            self.gl.stats["param_lists"] += 1
        elif t == "PARAM_REQUEST_READ":
            self._read(msg)
        elif t == "PARAM_SET":
            self._set(msg)

    def _read(self, msg) -> None:
        defs = self._defs()
        if msg.param_index >= 0:
            if msg.param_index >= len(defs):
                self.gl.statustext(M.MAV_SEVERITY_WARNING, f"Param index {msg.param_index} out of range")
                return
            self.gl.send(self.value_msg(msg.param_index))
            return
        try:
            self._send_value(msg.param_id)
        except (KeyError, ValueError):
            self.gl.statustext(M.MAV_SEVERITY_WARNING, f"Unknown param {msg.param_id}")

    def _set(self, msg) -> None:
        name = msg.param_id
        try:
            index = self.table.index(name)
        except (KeyError, ValueError):
            self.gl.stats["param_sets_rejected"] += 1
            self.gl.statustext(M.MAV_SEVERITY_WARNING, f"Unknown param {name}")
            return
        d = self._defs()[index]
        value = float(msg.param_value)
        if math.isfinite(value):
            value = float32_decimal(value)
        reason = ""
        if msg.param_type != M.MAV_PARAM_TYPE_REAL32 and not (d.type == "int" and msg.param_type in _INT_TYPES):
            reason = f"wrong type {msg.param_type} for {d.type} param"
        elif not math.isfinite(value):
            reason = "value is not finite"
        else:
            self._own_set = name
            try:
                ok, reason = self.table.set(name, value)
            finally:
                self._own_set = None
            if ok:
                reason = ""
                self.gl.stats["param_sets"] += 1
            elif not reason:
                reason = "rejected"
        if reason:
            self.gl.stats["param_sets_rejected"] += 1
            self.gl.statustext(M.MAV_SEVERITY_WARNING, f"{name} unchanged: {reason}")
        self.gl.send(self.value_msg(index))
