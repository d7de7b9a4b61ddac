"""The repository is self-contained: no tracked file points at documents outside it or carries
ticket tags. Rules and equations are cited as docs/contracts.md#<anchor> or docs/model.md#<anchor>."""
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Built from pieces so that this file does not match its own patterns.
_FORBIDDEN = [
    re.compile(re.escape("CONTRACTS" + ".md")),
    re.compile(re.escape("ERRATA" + ".md")),
    re.compile(re.escape(".." + "/shared")),
    re.compile("/work" + "/shared"),
    re.compile(r"\bissue" + r"\s*#\s*\d+", re.IGNORECASE),
    re.compile(r"\bper issue" + r"\s+\d+", re.IGNORECASE),
    re.compile(r"#\d+" + r" item \d+", re.IGNORECASE),
    re.compile("coordinated-control" + "-airship-ascent"),
]
_ANCHOR_REF = re.compile(r"docs/(contracts|model)\.md#([A-Za-z0-9_-]+)")
_ANCHOR_DEF = re.compile(r'<a id="([^"]+)"></a>')


def _tracked_files() -> list[Path]:
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    return [ROOT / name for name in out.decode("utf-8").split("\0") if name]


def _texts():
    for path in _tracked_files():
        if not path.is_file():
            continue  # deleted in the working tree, not yet committed
        data = path.read_bytes()
        if b"\0" in data[:8192]:
            continue  # binary
        yield path.relative_to(ROOT).as_posix(), data.decode("utf-8", errors="replace")


def test_no_outside_documents_or_ticket_tags():
    hits = []
    for name, text in _texts():
        for lineno, line in enumerate(text.splitlines(), 1):
            for pattern in _FORBIDDEN:
                match = pattern.search(line)
                if match:
                    hits.append(f"{name}:{lineno}: {match.group(0)!r}")
    assert not hits, "references outside the repository or ticket tags:\n" + "\n".join(hits)


def test_doc_anchors_exist():
    anchors = {doc: set(_ANCHOR_DEF.findall((ROOT / "docs" / f"{doc}.md").read_text(encoding="utf-8")))
               for doc in ("contracts", "model")}
    missing = []
    for name, text in _texts():
        for lineno, line in enumerate(text.splitlines(), 1):
            for doc, anchor in _ANCHOR_REF.findall(line):
                if anchor not in anchors[doc]:
                    missing.append(f"{name}:{lineno}: docs/{doc}.md#{anchor}")
    assert not missing, "pointers to anchors that do not exist:\n" + "\n".join(missing)


def test_patterns_catch_what_they_guard():
    samples = ["see CONTRACTS" + ".md", "ERRATA" + ".md eq 33", "../" + "shared/paper", "(Issue" + " #4 section 2)",
               "issue" + "#12", "per issue" + " 9", "#8" + " item 3"]
    for sample in samples:
        assert any(p.search(sample) for p in _FORBIDDEN), sample
    assert not any(p.search("docs/model.md#eq-33, the corrected valve law") for p in _FORBIDDEN)
