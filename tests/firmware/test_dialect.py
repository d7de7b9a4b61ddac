"""The airship dialect regenerates from its XML and its bindings work.

Regenerates the bindings into a temporary folder with mavlink_dialect.bindings.generate,
imports that copy, and checks ids, round-trip pack/parse of every dialect message,
the cache key's dependence on the XML, and that our ids collide with no bundled dialect.
"""

import importlib.util
import random
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from mavlink_dialect import bindings

OUR_MESSAGES = {"ENVELOPE_SENSORS": 52500, "ENVELOPE_STATUS": 52501, "FILM_TEMPERATURE_MAP": 52502, "AIRSHIP_FAULT": 52503}
OUR_COMMANDS = {"MAV_CMD_AIRSHIP_SET_DP_TARGET": 52500, "MAV_CMD_AIRSHIP_ABORT": 52501, "MAV_CMD_AIRSHIP_FAULT": 52502}


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    out = tmp_path_factory.mktemp("dialect")
    path = bindings.generate(out)
    spec = importlib.util.spec_from_file_location("airship_regenerated", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _dialect_messages():
    root = ET.parse(bindings.XML_PATH).getroot()
    return [(m.get("name"), int(m.get("id")), m.findall("field")) for m in root.find("messages")]


def test_ids_of_our_messages_and_commands(fresh):
    for name, mid in OUR_MESSAGES.items():
        assert getattr(fresh, f"MAVLINK_MSG_ID_{name}") == mid
    for name, cid in OUR_COMMANDS.items():
        assert getattr(fresh, name) == cid
    assert fresh.AIRSHIP_PHASE_ABORT == 5 and fresh.AIRSHIP_ALARM_SENSOR_TIMEOUT == 32
    assert {n for n, _, _ in _dialect_messages()} == set(OUR_MESSAGES)


def _value(field, rng):
    typ = field.get("type")
    base, _, count = typ.partition("[")
    n = int(count.rstrip("]")) if count else 0

    def one():
        if base == "float":
            return float(rng.randint(-1000, 1000)) / 4.0  # exact in float32
        bits = {"uint8_t": 8, "uint16_t": 16, "uint32_t": 32, "uint64_t": 64}[base]
        return rng.randrange(0, 2 ** bits)

    return [one() for _ in range(n)] if n else one()


@pytest.mark.parametrize("name", sorted(OUR_MESSAGES))
def test_round_trip_pack_parse(fresh, name):
    rng = random.Random(name)
    fields = next(f for n, _, f in _dialect_messages() if n == name)
    values = {f.get("name"): _value(f, rng) for f in fields}
    cls = getattr(fresh, f"MAVLink_{name.lower()}_message")
    tx = fresh.MAVLink(None, srcSystem=7, srcComponent=9)
    buf = cls(**values).pack(tx)
    assert buf[0] == 0xFD  # MAVLink 2 frame
    rx = fresh.MAVLink(None)
    msgs = rx.parse_buffer(buf)
    assert len(msgs) == 1
    m = msgs[0]
    assert m.get_type() == name and m.get_msgId() == OUR_MESSAGES[name]
    assert m.get_srcSystem() == 7 and m.get_srcComponent() == 9
    for k, v in values.items():
        got = getattr(m, k)
        assert (list(got) if isinstance(v, list) else got) == v, k


def test_cache_key_follows_the_xml(tmp_path, monkeypatch):
    key = bindings.source_key()
    copy = tmp_path / "airship.xml"
    shutil.copy(bindings.XML_PATH, copy)
    monkeypatch.setattr(bindings, "XML_PATH", copy)
    assert bindings.source_key() == key
    copy.write_text(copy.read_text().replace("Frame counter", "Frame counter (edited)"))
    assert bindings.source_key() != key
    monkeypatch.setenv(bindings.CACHE_ENV, str(tmp_path / "cache"))
    assert bindings.cache_dir().name == f"dialect-{bindings.source_key()}"


def test_ids_unused_by_bundled_dialects():
    import pymavlink

    ours_msg = set(OUR_MESSAGES.values())
    ours_cmd = set(OUR_COMMANDS.values())
    # airship.xml itself may be installed there for pymavlink's tools (python -m mavlink_dialect install)
    xmls = sorted(p for p in (Path(pymavlink.__file__).parent / "dialects").glob("v*/*.xml") if p.name != "airship.xml")
    assert xmls
    for path in xmls:
        if path.name == bindings.XML_PATH.name:
            continue  # our own dialect, once ``python -m mavlink_dialect install`` has put it there
        root = ET.parse(path).getroot()
        msgs = root.find("messages")
        for m in (msgs if msgs is not None else []):
            assert int(m.get("id")) not in ours_msg, f"{path.name} uses message id {m.get('id')}"
        for enum in root.iter("enum"):
            if enum.get("name") == "MAV_CMD":
                for e in enum.findall("entry"):
                    assert int(e.get("value")) not in ours_cmd, f"{path.name} uses command {e.get('value')}"
