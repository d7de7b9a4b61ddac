"""Checks on a :class:`firmware_sim.app.SitlConfig` where it enters the SITL (command line, ``run_flight``, tests).

Each rule answers with one line naming the field, the value and what is allowed, so that a bad value is
refused before any link opens instead of failing deep inside a run (a NaN frame period) or running forever
(a frame period of years). Parameters (``CTRL_RATE_HZ`` ...) are checked by the parameter table itself.
"""

from __future__ import annotations

import math
import numbers

#: Plant frame period of the in-process plant (s), as ``airship-plant open-loop --dt-s`` accepts. The SITL
#: then refuses more than min(1 s, PLS_TJUMP_S, SENS_TIMEOUT_S), judged with the parameters: the plausibility
#: monitor integrates the commanded valve flow over at most 1 s steps.
PLANT_DT_RANGE_S = (1e-3, 10.0)
SEED_MAX = 2**64 - 1  # what numpy's SeedSequence takes as one entropy word
MAVLINK_ID_RANGE = (1, 255)  # 0 is the broadcast address, not an identity


def _number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _integer(x) -> bool:  # numpy integers too (a campaign's seeds)
    return isinstance(x, numbers.Integral) and not isinstance(x, bool)


def config_errors(cfg, names: dict[str, str] | None = None) -> list[str]:
    """Every problem with ``cfg``, one line each (empty: the configuration can run). ``names`` maps a field
    to what the user typed for it (a command line's ``--max-sim-s``); unmapped fields go by their own name."""
    names = names or {}
    n = lambda field: names.get(field, field)  # noqa: E731
    errors = []
    if not (_integer(cfg.seed) and 0 <= cfg.seed <= SEED_MAX):
        errors.append(f"{n('seed')} {cfg.seed!r}: must be an integer in [0, 2^64-1]")
    if not (_number(cfg.speedup) and math.isfinite(cfg.speedup) and cfg.speedup > 0):
        errors.append(f"{n('speedup')} {cfg.speedup!r}: must be a finite number > 0")
    if cfg.max_sim_s is not None and not (_number(cfg.max_sim_s) and cfg.max_sim_s >= 0):  # inf: no limit
        errors.append(f"{n('max_sim_s')} {cfg.max_sim_s!r}: must be a number >= 0 s")
    lo, hi = PLANT_DT_RANGE_S
    if cfg.plant_dt_s is not None and not (_number(cfg.plant_dt_s) and lo <= cfg.plant_dt_s <= hi):
        errors.append(f"{n('plant_dt_s')} {cfg.plant_dt_s!r}: must be in [{lo:g}, {hi:g}] s")
    if not (_number(cfg.hil_timeout_s) and math.isfinite(cfg.hil_timeout_s) and cfg.hil_timeout_s > 0):
        errors.append(f"{n('hil_timeout_s')} {cfg.hil_timeout_s!r}: must be a finite number > 0 s")
    if not (_number(cfg.record_hz) and math.isfinite(cfg.record_hz) and cfg.record_hz >= 0):
        errors.append(f"{n('record_hz')} {cfg.record_hz!r}: must be a finite number >= 0 Hz")
    id_lo, id_hi = MAVLINK_ID_RANGE
    for name in ("sysid", "compid"):
        value = getattr(cfg, name)
        if not (_integer(value) and id_lo <= value <= id_hi):
            errors.append(f"{n(name)} {value!r}: must be an integer in [{id_lo}, {id_hi}]")
    if not (isinstance(cfg.gcs_urls, (list, tuple)) and all(isinstance(u, str) for u in cfg.gcs_urls)):
        errors.append(f"{n('gcs_urls')} {cfg.gcs_urls!r}: must be a list of link URLs")
    if cfg.hil_url is not None and not isinstance(cfg.hil_url, str):
        errors.append(f"{n('hil_url')} {cfg.hil_url!r}: must be a link URL or None (in-process plant)")
    if not isinstance(cfg.param_overrides, dict):
        errors.append(f"{n('param_overrides')} {cfg.param_overrides!r}: must be a mapping NAME -> value")
    return errors
