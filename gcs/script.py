"""``airship-gcs run SCRIPT``: console commands one per line; the first failure stops with exit 1."""

from __future__ import annotations

from pathlib import Path

from gcs.commands import execute
from gcs.session import Session


def run_lines(s: Session, lines: list[str], *, echo: bool = True) -> int:
    for n, raw in enumerate(lines, 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if echo:
            s.out(f"> {line}")
        res = execute(s, line)
        if res.text:
            s.out(res.text)
        if not res.ok:
            s.out(f"line {n}: FAILED: {line}")
            return 1
        if s.quit_requested:
            break
    return 0


def run_script(s: Session, path: Path) -> int:
    return run_lines(s, Path(path).read_text().splitlines())
