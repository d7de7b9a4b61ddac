"""A campaign's results folder: Parquet parts written as flights complete, read back for resume and report.

Layout of DIR::

    campaign.json              what ran: name, hash, sampler, inputs, success criteria
    flights/part-00000.parquet one row per flight (inputs, summary, outcome, wall time)
    tracks/part-00000.parquet  the same flights' decimated time series (long format)

A part is written to a temporary name and renamed, tracks before flights, so a
killed run leaves only whole parts; a flight counts as done once its row is in a
flights part. Rows whose status is ``lost`` (the worker died on every retry) are
flown again on resume; the newest row of a sample wins. A part that cannot be read
(truncated, corrupt) is skipped with a warning naming it; on resume a damaged
flights part is renamed to ``part-NNNNN.parquet.damaged`` and its flights are flown again.
"""

from __future__ import annotations

import json
import logging
import math
import os
from dataclasses import asdict
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from campaign.sampling import SAMPLERS
from campaign.spec import CampaignError, CampaignSpec

log = logging.getLogger(__name__)


def _describe(spec: CampaignSpec) -> dict:
    return {
        "name": spec.name, "description": spec.description, "source": spec.source, "hash": spec.digest,
        "sampler": spec.sampler, "samples": spec.samples, "flights": spec.flights, "seed": spec.seed,
        "scenario": spec.scenario.path, "vehicle_config": spec.vehicle_config, "max_sim_s": spec.max_sim_s,
        "params": spec.params,
        "overrides": {k: str(v) for k, v in spec.overrides.items()},
        "inputs": [{"name": i.name, "key": i.scenario_key, "param": i.param, "dist": i.dist.kind,
                    "args": {k: (v if isinstance(v, (int, float, list)) else str(v)) for k, v in i.dist.args}}
                   for i in spec.inputs],
        "faults": [{"name": f.name, "probability": f.probability} for f in spec.faults],
        "success": asdict(spec.success),
    }


class ResultStore:
    def __init__(self, out_dir: Path, spec: CampaignSpec):
        self.dir = Path(out_dir)
        self.spec = spec
        meta = self.dir / "campaign.json"
        if meta.exists():
            old = _read_meta(meta, "; use another --out")
            if old["hash"] != spec.digest:
                raise CampaignError(f"{self.dir} holds campaign {old.get('name')!r} (hash {old.get('hash')}), "
                                    f"not this one (hash {spec.digest}); use another --out")
        for sub in ("flights", "tracks"):
            (self.dir / sub).mkdir(parents=True, exist_ok=True)
        if not meta.exists():
            tmp = meta.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(_describe(spec), indent=2, default=str) + "\n")
            os.replace(tmp, meta)
        # Numbers of damaged parts set aside are never reused: a new part cannot collide with one.
        taken = [_part_number(p) for sub in ("flights", "tracks") for p in (self.dir / sub).glob("part-*.parquet*")]
        self._next = 1 + max((n for n in taken if n is not None), default=-1)

    def completed(self) -> set[int]:
        """Sample indices with a row that need not be flown again (a damaged flights part is set aside)."""
        damaged: list[str] = []
        df = read_flights(self.dir, damaged, columns=["campaign_hash", "status"])  # not the summaries (GBs at 10^6)
        for rel in damaged:
            part = self.dir / rel
            try:
                os.replace(part, part.with_name(part.name + ".damaged"))  # kept for inspection, out of the glob
            except OSError as exc:
                raise CampaignError(f"{part}: damaged and cannot be set aside ({exc.strerror or exc})") from None
            log.warning("%s set aside as %s.damaged: its flights are flown again", rel, part.name)
        if df.empty:
            return set()
        df = df[(df["campaign_hash"] == self.spec.digest) & (df["status"] != "lost")]
        return set(int(i) for i in df["sample_index"])

    def write(self, rows: list[dict], tracks: list[dict]) -> None:
        if not rows:
            return
        n = self._next
        self._next += 1
        if tracks:
            cols: dict[str, list] = {}
            for t in tracks:
                for k, v in t.items():
                    cols.setdefault(k, []).extend(v)
            _write(pa.table(cols), self.dir / "tracks" / f"part-{n:05d}.parquet")
        _write(pa.Table.from_pylist(rows), self.dir / "flights" / f"part-{n:05d}.parquet")


def _write(table: pa.Table, path: Path) -> None:
    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _part_number(p: Path) -> int | None:
    digits = p.name.split(".")[0].partition("-")[2]
    return int(digits) if digits.isdigit() else None


def _read(dir_: Path, sub: str, damaged: list[str] | None = None, columns: list[str] | None = None) -> pd.DataFrame:
    """The parts of ``sub`` in one frame; an unreadable part is skipped, named in a warning and in ``damaged``.
    ``columns``: only these are kept (each part is still read whole, one at a time, so that damage anywhere in
    it is found, while memory holds one part and the kept columns of the rest)."""
    frames = []
    for p in sorted((Path(dir_) / sub).glob("part-*.parquet")):
        n = _part_number(p)
        if n is None:
            continue
        try:
            table = pq.read_table(p)
            if columns is not None:
                table = table.select([c for c in columns if c in table.column_names])
            df = table.to_pandas()
        except (pa.ArrowException, OSError) as exc:  # truncated (no footer), corrupt pages, unreadable
            log.warning("%s/%s is damaged, skipped: %s", sub, p.name, str(exc).splitlines()[0] if str(exc) else exc)
            if damaged is not None:
                damaged.append(f"{sub}/{p.name}")
            continue
        df["part"] = n
        frames.append(df)
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _normalise(df: pd.DataFrame) -> pd.DataFrame:
    """One dtype per column whatever the batching: a part of failed flights stores its numbers as nulls."""
    for col in df.columns:
        if not (df[col].dtype == object or isinstance(df[col].dtype, pd.StringDtype)):
            continue
        values = df[col].dropna()
        if len(values) and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
            df[col] = pd.to_numeric(df[col], errors="coerce").astype(float)
        else:  # strings, dates, flags: missing is None, never a float NaN
            df[col] = df[col].astype(object).where(df[col].notna(), None)
    return df


def read_flights(dir_: Path, damaged: list[str] | None = None, columns: list[str] | None = None) -> pd.DataFrame:
    """One row per sample (the newest readable), sorted by sample index; damaged parts are added to ``damaged``.
    ``columns``: only these (``sample_index`` and ``part`` are always there)."""
    if columns is not None:
        columns = ["sample_index", *columns]
    df = _read(dir_, "flights", damaged, columns)
    if df.empty:
        return df
    df = df.sort_values(["sample_index", "part"]).drop_duplicates("sample_index", keep="last")
    return _normalise(df.reset_index(drop=True))


def read_tracks(dir_: Path, flights: pd.DataFrame | None = None, damaged: list[str] | None = None) -> pd.DataFrame:
    """The time series of the kept flight rows (tracks of superseded parts dropped)."""
    flights = read_flights(dir_, damaged) if flights is None else flights
    tr = _read(dir_, "tracks", damaged)
    if tr.empty or flights.empty:
        return pd.DataFrame()
    keep = flights[["sample_index", "part"]]
    return tr.merge(keep, on=["sample_index", "part"]).sort_values(["sample_index", "time_s"]).reset_index(drop=True)


def load_meta(dir_: Path) -> dict:
    p = Path(dir_) / "campaign.json"
    if not p.exists():
        raise CampaignError(f"{dir_}: no campaign.json; not a campaign results folder")
    return _read_meta(p)


def _kind(v) -> str:
    return "a list" if isinstance(v, list) else "an object" if isinstance(v, dict) else f"{type(v).__name__} {v!r:.40}"


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


#: key -> (what it must be, test) of the campaign.json that ResultStore writes (what run and report read)
_META = {
    "name": ("a string", lambda v: isinstance(v, str)),
    "hash": ("a string", lambda v: isinstance(v, str) and bool(v)),
    "sampler": (f"one of {'|'.join(SAMPLERS)}", lambda v: isinstance(v, str) and v in SAMPLERS),
    "samples": ("an integer >= 1", lambda v: _is_int(v) and v >= 1),
    "flights": ("an integer >= 1", lambda v: _is_int(v) and v >= 1),
    "seed": ("an integer >= 0", lambda v: _is_int(v) and v >= 0),
    "success": ("an object", lambda v: isinstance(v, dict)),
    "inputs": ('a list of objects with "name" and "dist" strings',
               lambda v: isinstance(v, list) and all(isinstance(i, dict) and isinstance(i.get("name"), str)
                                                     and isinstance(i.get("dist"), str) for i in v)),
    "faults": ('a list of objects with a "name" string',
               lambda v: isinstance(v, list) and all(isinstance(f, dict) and isinstance(f.get("name"), str)
                                                     for f in v)),
}
_META_OPTIONAL = {
    "max_sim_s": ("a number > 0", lambda v: isinstance(v, (int, float)) and not isinstance(v, bool)
                  and math.isfinite(v) and v > 0),
}


def _read_meta(p: Path, hint: str = "") -> dict:
    """A results folder's campaign.json, checked for what run and report read from it (one-line errors)."""
    try:
        meta = json.loads(p.read_text())
    except (OSError, ValueError) as exc:  # unreadable, not UTF-8, not JSON
        raise CampaignError(f"{p}: unreadable ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})"
                            f"{hint}") from None
    if not isinstance(meta, dict):
        raise CampaignError(f"{p}: not a campaign.json of airship-campaign (a JSON object), but {_kind(meta)}{hint}")
    for key, (what, ok) in _META.items():
        if key not in meta:
            raise CampaignError(f"{p}: damaged or not written by airship-campaign: no key {key!r}{hint}")
        if not ok(meta[key]):
            raise CampaignError(f"{p}: damaged or not written by airship-campaign: {key} = {meta[key]!r:.60} "
                                f"must be {what}{hint}")
    for key, (what, ok) in _META_OPTIONAL.items():
        if key in meta and not ok(meta[key]):
            raise CampaignError(f"{p}: damaged or not written by airship-campaign: {key} = {meta[key]!r:.60} "
                                f"must be {what}{hint}")
    return meta
