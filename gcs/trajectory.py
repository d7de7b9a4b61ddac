"""Ascent profiles (altitude/climb-speed segments) from TOML, CSV or a name, and their mission form.

The mission form and its validation rules are the dialect's (:mod:`mavlink_dialect.ascent`),
the same the vehicle applies: each segment is the pair
``MAV_CMD_DO_CHANGE_SPEED(param1=2 climb, param2=v)`` then
``MAV_CMD_NAV_WAYPOINT(frame GLOBAL_RELATIVE_ALT_INT, z=top altitude)``, seq from 0. A
mission that breaks a rule (e.g. a trailing speed item) raises ProfileError here as it is
refused there. The paper's profile (§4.1.2, eq 35-37 with v_r = 0.5 m/s) is 0.5 m/s to 7 km,
then 2 v_r = 1.0 m/s to 20 km; the vehicle shapes the transitions.
"""

from __future__ import annotations

import csv
import io
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from gcs.mission import MissionItem
from gcs.textfile import TextFileError, read_user_text
from mavlink_dialect import ascent, mavlink

SPEED_TYPE_CLIMB = ascent.SPEED_TYPE_CLIMB


class ProfileError(ascent.ProfileError):
    """Bad profile file or mission; one line for the user."""

    def __init__(self, text: str, result: int = mavlink.MAV_MISSION_ERROR):
        super().__init__(result, text)


Segment = ascent.Segment


@dataclass(frozen=True)
class Profile:
    name: str
    segments: tuple[Segment, ...]

    @property
    def ceiling_m(self) -> float:
        return self.segments[-1].top_altitude_m

    def validate(self) -> "Profile":
        """The dialect's structural rules within SANE_LIMITS (the vehicle adds its parameter limits)."""
        try:
            ascent.check_segments(self.segments, SANE_LIMITS)
        except ascent.ProfileError as exc:
            raise ProfileError(f"profile {self.name!r}: {exc}", exc.result) from None
        return self


#: What any airship profile stays within, checked before a value reaches the (float32) mission items:
#: above 100 km is space, and 100 m/s is no balloon climb. The vehicle's own limits are tighter.
SANE_LIMITS = ascent.Limits(climb_min_mps=1e-3, climb_max_mps=100.0, ceiling_max_m=100_000.0)
TOML_KEYS = ("name", "segment")
SEGMENT_KEYS = ("top_altitude_m", "climb_mps")
#: A profile is a handful of segments; anything this large is the wrong file.
PROFILE_MAX_BYTES = 1 << 20
CSV_COLUMNS = ("top_altitude_m", "climb_mps")


def builtin_names() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files("gcs.profiles").iterdir() if p.name.endswith(".toml"))


def load_profile(spec: str | Path) -> Profile:
    """A file path (.toml / .csv) or a built-in name such as ``paper``."""
    path = Path(spec)
    if not path.exists():
        name = str(spec)
        res = resources.files("gcs.profiles") / f"{name}.toml"
        if not res.is_file():
            raise ProfileError(f"no profile file or built-in profile {name!r} (built-ins: {', '.join(builtin_names())})")
        return parse_toml(res.read_text(), name)
    try:
        text = read_user_text(path, PROFILE_MAX_BYTES)
    except TextFileError as exc:
        raise ProfileError(f"{path}: {exc}, not an ascent profile") from None
    if path.suffix.lower() == ".csv":
        return parse_csv(text, path.stem)
    return parse_toml(text, path.stem, str(path))


def parse_toml(text: str, default_name: str, where: str | None = None) -> Profile:
    """``where`` (the file) begins each error; the name otherwise."""
    where = where or default_name
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ProfileError(f"{where}: {exc}") from None
    unknown = sorted(set(doc) - set(TOML_KEYS))
    if unknown:
        raise ProfileError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(TOML_KEYS)}; "
                           f"[[segment]] holds {', '.join(SEGMENT_KEYS)})")
    rows = doc.get("segment") or []
    if not isinstance(rows, list):
        raise ProfileError(f"{where}: 'segment' must be an array of tables ([[segment]])")
    for r in rows:
        extra = sorted(set(r) - set(SEGMENT_KEYS)) if isinstance(r, dict) else []
        if extra:
            raise ProfileError(f"{where}: [[segment]]: unknown key {extra[0]!r} (allowed: {', '.join(SEGMENT_KEYS)})")
        missing = [k for k in SEGMENT_KEYS if not isinstance(r, dict) or k not in r]
        if missing:
            raise ProfileError(f"{where}: each [[segment]] needs top_altitude_m and climb_mps "
                               f"(missing {missing[0]!r})")
        for k in SEGMENT_KEYS:
            # TOML bool is an int subclass and float("5") parses: both would slip through float()
            if isinstance(r[k], bool) or not isinstance(r[k], (int, float)):
                raise ProfileError(f"{where}: [[segment]] {k} = {r[k]!r}: not a number")
    segs = tuple(Segment(float(r["top_altitude_m"]), float(r["climb_mps"])) for r in rows)
    name = doc.get("name", default_name)
    if not isinstance(name, str):
        raise ProfileError(f"{where}: name = {name!r}: not a string")
    return Profile(name, segs).validate()


def parse_csv(text: str, name: str) -> Profile:
    """Columns top_altitude_m,climb_mps (header optional, and then exactly that; '#' lines are comments)."""
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    segs = []
    for i, row in enumerate(csv.reader(io.StringIO("\n".join(lines)))):
        cells = [c.strip() for c in row]
        if i == 0 and [c.lower() for c in cells] == list(CSV_COLUMNS):
            continue  # the header
        try:
            if len(cells) != len(CSV_COLUMNS):
                raise ValueError
            segs.append(Segment(float(cells[0]), float(cells[1])))
        except ValueError:
            raise ProfileError(f"{name}: CSV row {i + 1} {row!r}: expected {','.join(CSV_COLUMNS)} "
                               "(two numbers; an optional header naming them)") from None
    return Profile(name, tuple(segs)).validate()


def to_mission(profile: Profile) -> list[MissionItem]:
    return [MissionItem(e.command, e.frame, e.param1, e.param2, e.param3, z=e.z) for e in ascent.encode(profile.segments)]


def from_mission(items: list[MissionItem], name: str = "downloaded") -> Profile:
    """Items -> Profile by the dialect's rules; raises ProfileError as the vehicle would refuse them."""
    try:
        segments, _ = ascent.decode(items)
    except ascent.ProfileError as exc:
        raise ProfileError(f"mission {name!r}: {exc}", exc.result) from None
    return Profile(name, segments)


def toml_string(text: str) -> str:
    """``text`` as a TOML basic string: backslash, quote and control characters escaped, the rest (beyond
    the BMP too) as is; JSON's surrogate-pair escapes are not TOML."""
    def esc(ch: str) -> str:
        if ch in '"\\':
            return "\\" + ch
        if ch < " " or ch == "\x7f":
            return f"\\u{ord(ch):04X}"
        return ch
    return '"' + "".join(esc(ch) for ch in text) + '"'


def to_toml(profile: Profile) -> str:
    out = [f"name = {toml_string(profile.name)}", ""]
    for s in profile.segments:
        # repr round-trips a float exactly, so upload(download(x)) == x
        out += ["[[segment]]", f"top_altitude_m = {float(s.top_altitude_m)!r}", f"climb_mps = {float(s.climb_mps)!r}", ""]
    return "\n".join(out)
