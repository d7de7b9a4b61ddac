"""Generate, cache and load the pymavlink bindings of ``airship.xml``.

Nothing generated is edited by hand: the bindings are produced by pymavlink's
mavgen from the XML on first import, cached under a key that hashes the XML,
the bundled ``common.xml`` family and the pymavlink version, and regenerated
whenever any of them changes.

The cached module is registered as ``pymavlink.dialects.v20.airship`` (by
appending the cache folder to that package's ``__path__``), so
``mavutil.mavlink_connection(url, dialect="airship")`` works once
``MAVLINK20`` is set, which :func:`load` does.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import io
import logging
import os
import shutil
import sys
import tempfile
from pathlib import Path
from types import ModuleType

log = logging.getLogger(__name__)

DIALECT_NAME = "airship"
XML_PATH = Path(__file__).with_name("airship.xml")
#: The common.xml family that airship.xml includes; shipped inside the pymavlink wheel.
INCLUDED_XML = ("common.xml", "standard.xml", "minimal.xml")
CACHE_ENV = "AIRSHIP_DIALECT_CACHE"


def _pymavlink_v20_dir() -> Path:
    import pymavlink.dialects.v20 as v20

    return Path(list(v20.__path__)[0])


def source_key() -> str:
    """Hash of everything the generated module depends on."""
    import pymavlink

    h = hashlib.sha256()
    h.update(XML_PATH.read_bytes())
    for name in INCLUDED_XML:
        h.update((_pymavlink_v20_dir() / name).read_bytes())
    h.update(getattr(pymavlink, "__version__", "unknown").encode())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Folder for generated bindings: $AIRSHIP_DIALECT_CACHE, else ~/.cache/airship-sitl."""
    root = os.environ.get(CACHE_ENV) or os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "airship-sitl"
    )
    return Path(root) / f"dialect-{source_key()}"


def generate(out_dir: Path) -> Path:
    """Run mavgen (wire protocol 2.0) on airship.xml; return the generated .py path.

    mavgen resolves ``<include>`` relative to the including file, so the XML and
    the common.xml family are copied side by side into a temporary folder first.
    """
    from pymavlink.generator import mavgen, mavparse

    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{DIALECT_NAME}.py"
    with tempfile.TemporaryDirectory() as tmp:
        shutil.copy(XML_PATH, Path(tmp) / XML_PATH.name)
        for name in INCLUDED_XML:
            shutil.copy(_pymavlink_v20_dir() / name, Path(tmp) / name)
        partial = Path(tmp) / f"{DIALECT_NAME}.py"
        opts = mavgen.Opts(
            str(partial), wire_protocol=mavparse.PROTOCOL_2_0, language="Python3", validate=True
        )
        saved = sys.stdout
        sys.stdout = io.StringIO()  # mavgen prints progress on stdout
        try:
            ok = mavgen.mavgen(opts, [str(Path(tmp) / XML_PATH.name)])
        finally:
            chatter, sys.stdout = sys.stdout.getvalue(), saved
        if not ok or not partial.exists():
            raise RuntimeError(f"mavgen failed on {XML_PATH}: {chatter.strip()}")
        # Atomic replace: several processes may generate at once (tests, SITL, GCS).
        staged = out_dir / f".{DIALECT_NAME}.{os.getpid()}.py"
        shutil.copy(partial, staged)
        os.replace(staged, target)
    log.debug("generated %s", target)
    return target


def ensure_generated() -> Path:
    """Folder holding an up-to-date ``airship.py``; generates it when missing or stale."""
    folder = cache_dir()
    if not (folder / f"{DIALECT_NAME}.py").exists():
        generate(folder)
    return folder


def load() -> ModuleType:
    """Import and return the generated dialect module (``pymavlink.dialects.v20.airship``)."""
    os.environ.setdefault("MAVLINK20", "1")
    modname = f"pymavlink.dialects.v20.{DIALECT_NAME}"
    if modname in sys.modules:
        return sys.modules[modname]
    folder = ensure_generated()
    import pymavlink.dialects.v20 as v20

    if str(folder) not in v20.__path__:
        v20.__path__.append(str(folder))
    spec = importlib.util.spec_from_file_location(modname, folder / f"{DIALECT_NAME}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[modname] = module
    spec.loader.exec_module(module)
    setattr(v20, DIALECT_NAME, module)
    return module
