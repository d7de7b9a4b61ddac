"""Distributions of uncertain inputs, each as an inverse CDF over the unit interval.

Every sampler (random, Latin hypercube, Sobol/Saltelli) draws points in the unit
hypercube; each input maps its coordinate u in [0, 1) through its inverse CDF
(``ppf``). That keeps the strata of a Latin hypercube and the structure of a
Saltelli design intact whatever the distribution.

Kinds and their keys (all values in the target's own unit):
  uniform       low, high
  normal        mean, std
  truncnormal   mean, std, low, high
  lognormal     median, sigma           (sigma: std of ln x)
  choice        values = [...], weights = [...] (optional, relative)
  date_range    start, end (TOML date-times with UTC offset), daily_window_h = [from, to] (optional,
                local hours of start's offset): uniform over the instants of the range that fall in the window
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timedelta
from typing import Any

from scipy import stats

_EPS = 1e-12

#: kind -> (required keys, optional keys)
KINDS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ()),
    "truncnormal": (("mean", "std", "low", "high"), ()),
    "lognormal": (("median", "sigma"), ()),
    "choice": (("values",), ("weights",)),
    "date_range": (("start", "end"), ("daily_window_h",)),
}


class DistributionError(ValueError):
    """A distribution table is invalid (one line)."""


@dataclass(frozen=True)
class Distribution:
    kind: str
    args: tuple[tuple[str, Any], ...]  # validated (key, value) pairs, in KINDS order

    def arg(self, key: str, default: Any = None) -> Any:
        return dict(self.args).get(key, default)

    def ppf(self, u: float) -> Any:
        """The value at quantile u (u is clipped into the open unit interval)."""
        u = min(max(float(u), _EPS), 1.0 - _EPS)
        a = dict(self.args)
        k = self.kind
        if k == "uniform":
            return a["low"] + u * (a["high"] - a["low"])
        if k == "normal":
            return float(stats.norm.ppf(u, loc=a["mean"], scale=a["std"]))
        if k == "truncnormal":
            lo, hi = (a["low"] - a["mean"]) / a["std"], (a["high"] - a["mean"]) / a["std"]
            return float(stats.truncnorm.ppf(u, lo, hi, loc=a["mean"], scale=a["std"]))
        if k == "lognormal":
            return float(a["median"] * math.exp(a["sigma"] * stats.norm.ppf(u)))
        if k == "choice":
            values, cum = a["values"], _cumulative(a.get("weights"), len(a["values"]))
            for value, c in zip(values, cum):
                if u < c:
                    return value
            return values[-1]
        return _date_ppf(a["start"], a["end"], a.get("daily_window_h"), u)

    @property
    def numeric(self) -> bool:
        """True when values are plain numbers (choice of numbers included)."""
        if self.kind == "date_range":
            return False
        if self.kind == "choice":
            return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.arg("values"))
        return True


def _cumulative(weights, n: int) -> list[float]:
    w = list(weights) if weights is not None else [1.0] * n
    total = sum(w)
    out, acc = [], 0.0
    for x in w:
        acc += x / total
        out.append(acc)
    return out


def _windows(start: datetime, end: datetime, window_h) -> list[tuple[datetime, datetime]]:
    if window_h is None:
        return [(start, end)]
    lo, hi = window_h
    out = []
    day = start.replace(hour=0, minute=0, second=0, microsecond=0)
    while day < end:
        a, b = max(day + timedelta(hours=lo), start), min(day + timedelta(hours=hi), end)
        if a < b:
            out.append((a, b))
        day += timedelta(days=1)
    return out


def _date_ppf(start: datetime, end: datetime, window_h, u: float) -> datetime:
    spans = _windows(start, end, window_h)
    total = sum((b - a).total_seconds() for a, b in spans)
    target = u * total
    for a, b in spans:
        length = (b - a).total_seconds()
        if target < length:
            return a + timedelta(seconds=round(target))
        target -= length
    return spans[-1][1]


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DistributionError(f"{where}: {key} = {value!r} must be a finite number")
    return float(value)


def parse_distribution(where: str, table: dict) -> Distribution:
    """Validate the distribution keys of an input table (``dist`` plus its kind's keys)."""
    kind = table.get("dist")
    if kind not in KINDS:
        raise DistributionError(f"{where}: dist = {kind!r} is not valid; allowed {'|'.join(KINDS)}")
    req, opt = KINDS[kind]
    for key in req:
        if key not in table:
            raise DistributionError(f"{where}: missing key {key} for dist = {kind!r}; required {', '.join(req)}")
    a = {key: table[key] for key in req + opt if key in table}
    if kind == "choice":
        values = a["values"]
        if not isinstance(values, list) or not values:
            raise DistributionError(f"{where}: values = {values!r} must be a non-empty list")
        w = a.get("weights")
        if w is not None and (not isinstance(w, list) or len(w) != len(values)
                              or any(_number(where, "weights", x) < 0 for x in w) or sum(w) <= 0):
            raise DistributionError(f"{where}: weights = {w!r} must be {len(values)} numbers >= 0, not all 0")
    elif kind == "date_range":
        for key in ("start", "end"):
            if not isinstance(a[key], datetime) or a[key].tzinfo is None:
                raise DistributionError(f"{where}: {key} = {a[key]!r} must be a TOML date-time with UTC offset")
        if not a["start"] < a["end"]:
            raise DistributionError(f"{where}: start = {a['start']} must be before end = {a['end']}")
        w = a.get("daily_window_h")
        if w is not None:
            if not (isinstance(w, list) and len(w) == 2 and 0 <= _number(where, "daily_window_h", w[0])
                    < _number(where, "daily_window_h", w[1]) <= 24):
                raise DistributionError(f"{where}: daily_window_h = {w!r} must be [from, to] with 0 <= from < to <= 24")
            if not _windows(a["start"], a["end"], w):
                raise DistributionError(f"{where}: daily_window_h = {w!r} leaves no instant between start and end")
    else:
        a = {key: _number(where, key, v) for key, v in a.items()}
        for key in ("std", "sigma"):
            if key in a and a[key] <= 0:
                raise DistributionError(f"{where}: {key} = {a[key]!r} must be > 0")
        if "low" in a and not a["low"] < a["high"]:
            raise DistributionError(f"{where}: low = {a['low']!r} must be < high = {a['high']!r}")
        if kind == "lognormal" and a["median"] <= 0:
            raise DistributionError(f"{where}: median = {a['median']!r} must be > 0")
    return Distribution(kind, tuple((key, a[key]) for key in req + opt if key in a))
