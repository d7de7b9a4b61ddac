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

import bisect
import math
from dataclasses import dataclass
from datetime import datetime, timedelta
from functools import cached_property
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

    # What ppf needs besides the arguments is computed once per distribution (a date range's windows over
    # three centuries are 10^5 days) and never pickled: a campaign spec travels to every worker.
    def __getstate__(self) -> dict:
        return {"kind": self.kind, "args": self.args}

    def __setstate__(self, state: dict) -> None:
        for key, value in state.items():
            object.__setattr__(self, key, value)

    @cached_property
    def _cum(self) -> list[float]:
        return _cumulative(self.arg("weights"), len(self.arg("values")))

    @cached_property
    def _spans(self) -> _Spans:
        return _Spans(_windows(self.arg("start"), self.arg("end"), self.arg("daily_window_h")))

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
            values = a["values"]
            for value, c in zip(values, self._cum):
                if u < c:
                    return value
            return values[-1]
        return self._spans.ppf(u)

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


class _Spans:
    """The instants of a date range that fall in its daily window, as consecutive spans of time; ``ppf``
    walks them to quantile u (the same instants, to the bit, as walking them one by one)."""

    def __init__(self, spans: list[tuple[datetime, datetime]]):
        self.spans = spans
        self.lengths = [(b - a).total_seconds() for a, b in spans]
        self.total = sum(self.lengths)
        # Whole seconds (any window of whole minutes, or of hours as TOML writes them): the running
        # remainder of the walk is exact, so a search over the cumulative lengths finds the same span.
        self.cum = None
        if all(x == int(x) for x in self.lengths) and self.total < 2.0**53:
            acc, self.cum = 0.0, []
            for x in self.lengths:
                acc += x
                self.cum.append(acc)

    def ppf(self, u: float) -> datetime:
        target = u * self.total
        if self.cum is not None:
            i = bisect.bisect_right(self.cum, target)
            if i == len(self.cum):
                return self.spans[-1][1]
            return self.spans[i][0] + timedelta(seconds=round(target - (self.cum[i - 1] if i else 0.0)))
        for (a, _b), length in zip(self.spans, self.lengths):  # fractions of seconds: the walk itself
            if target < length:
                return a + timedelta(seconds=round(target))
            target -= length
        return self.spans[-1][1]


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise DistributionError(f"{where}: {key} = {value!r} must be a finite number")
    return float(value)


def parse_distribution(where: str, table: dict) -> Distribution:
    """Validate the distribution keys of an input table (``dist`` plus its kind's keys)."""
    kind = table.get("dist")
    if not isinstance(kind, str) or kind not in KINDS:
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
        if w is not None and not math.isfinite(sum(w)):  # each finite, the sum not: every draw would be the last
            raise DistributionError(f"{where}: weights = {w!r} sum to {sum(w)!r}; allowed relative weights whose "
                                    "sum is finite (scale them down)")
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
    else:
        a = {key: _number(where, key, v) for key, v in a.items()}
        for key in ("std", "sigma"):
            if key in a and a[key] <= 0:
                raise DistributionError(f"{where}: {key} = {a[key]!r} must be > 0")
        if "low" in a and not a["low"] < a["high"]:
            raise DistributionError(f"{where}: low = {a['low']!r} must be < high = {a['high']!r}")
        if kind == "lognormal" and a["median"] <= 0:
            raise DistributionError(f"{where}: median = {a['median']!r} must be > 0")
    dist = Distribution(kind, tuple((key, a[key]) for key in req + opt if key in a))
    if kind == "date_range" and not dist._spans.spans:
        raise DistributionError(f"{where}: daily_window_h = {a['daily_window_h']!r} leaves no instant between start "
                                "and end")
    return dist
