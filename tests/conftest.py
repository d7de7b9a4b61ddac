"""Shared test setup: each test session generates the dialect bindings into its own cache folder."""

import atexit
import os
import shutil
import tempfile

# Generated bindings go to a per-session folder so tests never depend on a user's cache;
# subprocesses inherit the variable and reuse the same folder.
if "AIRSHIP_DIALECT_CACHE" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="airship-dialect-")
    os.environ["AIRSHIP_DIALECT_CACHE"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)
os.environ.setdefault("MAVLINK20", "1")
