"""Seeded link impairment: loss, latency, jitter, duplication, reordering, a bandwidth cap.

Any byte link URL takes the options as a query, e.g.
``udpout:127.0.0.1:14550?loss=0.3&latency_ms=200&jitter_ms=20&dup=0.01&reorder=0.01&bw_bps=57600&seed=1``
(``,`` separates options too, as in ``airship-gcs fly --link-impair loss=0.3,latency_ms=200``).
The options impair both directions at that end of the link, each direction with its own
random stream derived from ``seed``, so a run is reproducible.

=============  ========  =====================================================================
option         range     effect on each packet (UDP datagram, serial write/read chunk)
=============  ========  =====================================================================
``loss``       0..1      dropped with this probability
``dup``        0..1      delivered twice with this probability
``reorder``    0..1      held back by ``max(latency_ms, 20 ms)`` more than the others
``latency_ms`` >= 0      delivered this much later
``jitter_ms``  >= 0      plus a uniform -jitter..+jitter (never below zero); may reorder
``bw_bps``     > 0       serialised at this many bits/s; beyond 1 s of queue the tail drops
``seed``       integer   random streams (default 0)
=============  ========  =====================================================================

Time-based options read an injected clock (``monotonic_s()``): sim time on the
vehicle in lockstep, the ground station's clock on the GCS. Library code never
reads the wall clock itself.
"""

from __future__ import annotations

import dataclasses
import heapq
import math
import random

_PROB = ("loss", "dup", "reorder")
_TIMED = ("latency_ms", "jitter_ms", "bw_bps", "reorder")
_MIN_REORDER_S = 0.02
_MAX_QUEUE_S = 1.0


class ImpairmentError(ValueError):
    """A bad option; the message is one line for the user."""


@dataclasses.dataclass(frozen=True)
class Impairment:
    loss: float = 0.0
    latency_ms: float = 0.0
    jitter_ms: float = 0.0
    dup: float = 0.0
    reorder: float = 0.0
    bw_bps: float = math.inf
    seed: int = 0

    @property
    def needs_clock(self) -> bool:
        return any(getattr(self, k) not in (0.0, math.inf) for k in _TIMED)

    @property
    def active(self) -> bool:
        return self != Impairment(seed=self.seed)


_NAMES = tuple(f.name for f in dataclasses.fields(Impairment))


def parse_impairment(text: str) -> Impairment:
    """``"loss=0.3&latency_ms=200"`` (or ``,``-separated) -> Impairment; raises ImpairmentError."""
    values: dict = {}
    for item in text.replace(",", "&").split("&"):
        if not item.strip():
            continue
        key, sep, raw = item.partition("=")
        key, raw = key.strip(), raw.strip()
        if not sep or not raw:
            raise ImpairmentError(f"link option {item!r}: expected NAME=VALUE")
        if key not in _NAMES:
            raise ImpairmentError(f"unknown link option {key!r} (expected {', '.join(_NAMES)})")
        if key in values:
            raise ImpairmentError(f"link option {key} given twice")
        if key == "seed":
            try:
                values[key] = int(raw)
            except ValueError:
                raise ImpairmentError(f"link option seed={raw!r}: expected an integer") from None
            continue
        try:
            v = float(raw)
        except ValueError:
            raise ImpairmentError(f"link option {key}={raw!r}: expected a number") from None
        if key in _PROB and not 0.0 <= v <= 1.0:
            raise ImpairmentError(f"link option {key}={raw}: expected 0..1")
        if key in ("latency_ms", "jitter_ms") and not (math.isfinite(v) and v >= 0):
            raise ImpairmentError(f"link option {key}={raw}: expected a finite value >= 0")
        if key == "bw_bps" and not v > 0:
            raise ImpairmentError(f"link option {key}={raw}: expected > 0")
        values[key] = v
    return Impairment(**values)


class Impairer:
    """One direction: ``push(packet, now_s)`` then ``due(now_s)`` gives what leaves, in order of delivery."""

    def __init__(self, imp: Impairment, stream: str):
        self.imp = imp
        self.rng = random.Random(f"{imp.seed}:{stream}")
        self._queue: list = []  # heap of (due_s, n, packet)
        self._n = 0
        self._wire_free_s = -math.inf
        self.stats = {"packets": 0, "dropped": 0, "duplicated": 0, "reordered": 0, "overflow": 0}

    def __len__(self) -> int:
        return len(self._queue)

    def push(self, packet: bytes, now_s: float) -> None:
        imp, rng, st = self.imp, self.rng, self.stats
        st["packets"] += 1
        if imp.loss and rng.random() < imp.loss:
            st["dropped"] += 1
            return
        copies = 2 if imp.dup and rng.random() < imp.dup else 1
        st["duplicated"] += copies - 1
        for _ in range(copies):
            depart = now_s
            if imp.bw_bps != math.inf:
                start = max(now_s, self._wire_free_s)
                if start - now_s > _MAX_QUEUE_S:
                    st["overflow"] += 1
                    continue
                self._wire_free_s = start + len(packet) * 8.0 / imp.bw_bps
                depart = self._wire_free_s
            delay = imp.latency_ms * 1e-3
            if imp.jitter_ms:
                delay = max(0.0, delay + rng.uniform(-imp.jitter_ms, imp.jitter_ms) * 1e-3)
            if imp.reorder and rng.random() < imp.reorder:
                st["reordered"] += 1
                delay += max(imp.latency_ms * 1e-3, _MIN_REORDER_S)
            self._n += 1
            heapq.heappush(self._queue, (depart + delay, self._n, packet))

    def due(self, now_s: float) -> list[bytes]:
        q = self._queue
        out = []
        while q and q[0][0] <= now_s:
            out.append(heapq.heappop(q)[2])
        return out
