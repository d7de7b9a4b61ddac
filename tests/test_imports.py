"""Imports run one way: the plant is physics, the firmware sees it only over HIL, the GCS only over MAVLink.

* firmware_sim never imports plant, except firmware_sim/inproc_plant.py (the stand-in for an external plant);
* gcs imports neither plant nor firmware_sim;
* plant imports mavlink_dialect only in its HIL adapter (plant/hil.py, its serving loop plant/hil_serve.py and the
  acceptance tests in plant/hilcheck/), and never firmware_sim or gcs;
* mavlink_dialect (the contract) imports none of them;
* campaign (flights by the thousand) may import plant and firmware_sim, and nothing imports campaign;
* nothing imports the benchmark scripts in bench/.
Every import counts, including those inside functions.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("plant", "firmware_sim", "gcs", "mavlink_dialect", "campaign")
#: What an import may name besides the packages: the benchmark scripts (imported as ``bench`` or by file name).
NOT_IMPORTED = {"bench", *(p.stem for p in (ROOT / "bench").glob("*.py"))}


def imported_packages(path: Path, pkg: str) -> set[str]:
    """Top-level project packages ``path`` (a module of ``pkg``) imports anywhere in its body."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            found.add(pkg if node.level else (node.module or "").split(".")[0])
    return found & (set(PACKAGES) | NOT_IMPORTED)


def modules(pkg: str) -> list[Path]:
    return sorted((ROOT / pkg).rglob("*.py"))


HIL_ADAPTER = ("plant/hil.py", "plant/hil_serve.py")
ALLOWED = {
    "plant": lambda rel: ({"plant", "mavlink_dialect"} if rel in HIL_ADAPTER or rel.startswith("plant/hilcheck/")
                          else {"plant"}),
    "firmware_sim": lambda rel: ({"firmware_sim", "mavlink_dialect", "plant"} if rel == "firmware_sim/inproc_plant.py"
                                 else {"firmware_sim", "mavlink_dialect"}),
    "gcs": lambda rel: {"gcs", "mavlink_dialect"},
    "mavlink_dialect": lambda rel: {"mavlink_dialect"},
    "campaign": lambda rel: {"campaign", "plant", "firmware_sim", "mavlink_dialect"},
}


@pytest.mark.parametrize("pkg", PACKAGES)
def test_import_direction(pkg):
    files = modules(pkg)
    assert files, pkg
    bad = []
    for path in files:
        rel = path.relative_to(ROOT).as_posix()
        extra = imported_packages(path, pkg) - ALLOWED[pkg](rel)
        if extra:
            bad.append(f"{rel} imports {', '.join(sorted(extra))}")
    assert not bad, bad


def test_the_checker_sees_lazy_and_relative_imports(tmp_path):
    p = tmp_path / "m.py"
    p.write_text("import numpy\ndef f():\n    from plant.hil import HilBridge\n    import gcs.cli\n"
                 "from . import records\n")
    assert imported_packages(p, "firmware_sim") == {"plant", "gcs", "firmware_sim"}


def test_the_checker_sees_imports_of_campaign_and_of_the_benches(tmp_path):
    p = tmp_path / "m.py"
    p.write_text("def f():\n    import campaign.runner\n    import sitl_bench\n")
    assert imported_packages(p, "plant") == {"campaign", "sitl_bench"}
