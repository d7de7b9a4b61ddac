"""The verdict of an acceptance run: one line per check, totals, an exit code."""

from __future__ import annotations

from dataclasses import dataclass, field

PASS, FAIL, SKIP = "PASS", "FAIL", "SKIP"


@dataclass(frozen=True)
class CheckResult:
    name: str
    status: str  # PASS | FAIL | SKIP
    detail: str = ""


@dataclass
class Report:
    target: str
    results: list[CheckResult] = field(default_factory=list)
    #: Figures for the bench and for people: answer latency, line use, frame counts.
    figures: dict = field(default_factory=dict)
    #: Lines printed under the checks (the figures in words).
    notes: list[str] = field(default_factory=list)

    def add(self, name: str, ok: bool | None, detail: str = "") -> CheckResult:
        """ok None means SKIP (the detail says why)."""
        r = CheckResult(name, SKIP if ok is None else (PASS if ok else FAIL), detail)
        self.results.append(r)
        return r

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.results)

    @property
    def ok(self) -> bool:
        return self.count(FAIL) == 0 and self.count(PASS) > 0

    def lines(self) -> list[str]:
        width = max((len(r.name) for r in self.results), default=0)
        out = [f"hil-check {self.target}"]
        out += [f"{r.status}  {r.name:<{width}}  {r.detail}".rstrip() for r in self.results]
        out += [f"      {n}" for n in self.notes]
        out.append(f"{self.count(PASS)} passed, {self.count(FAIL)} failed, {self.count(SKIP)} skipped: "
                   f"{'ACCEPTED' if self.ok else 'REJECTED'}")
        return out

    def as_dict(self) -> dict:
        return {"target": self.target, "ok": self.ok, "figures": self.figures,
                "checks": [{"name": r.name, "status": r.status, "detail": r.detail} for r in self.results],
                "totals": {s: self.count(s) for s in (PASS, FAIL, SKIP)}}
