"""``airship-campaign report DIR``: what a campaign says, as PNGs plus summary.md and summary.json.

- success rate with its 95 % Wilson score interval, and the pass rate of each criterion;
- histograms of time to ceiling, ΔP min/max, peak thrust, exhausted air and gas superheat;
- altitude and ΔP envelopes (median, 5-95 %) against time from the flights' tracks;
- scatter of each outcome against each input, with Spearman rank correlations;
- for Sobol campaigns, first-order and total indices with their 95 % confidence half-widths (SALib).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from campaign.sampling import sobol_indices
from campaign.store import load_meta, read_flights, read_tracks

#: (column, label, scale) of the histogrammed metrics
METRICS = (("time_to_ceiling_s", "time to ceiling [h]", 1 / 3600.0), ("dp_min_pa", "ΔP min after 10 min [Pa]", 1.0),
           ("dp_max_pa", "ΔP max after 10 min [Pa]", 1.0), ("thrust_max_n", "peak thrust [N]", 1.0),
           ("air_exhausted_kg", "air exhausted [kg]", 1.0), ("gas_superheat_max_k", "max He superheat [K]", 1.0))
#: outcomes analysed for sensitivity (column, label)
OUTPUTS = (("time_to_ceiling_s", "time to ceiling"), ("dp_min_pa", "ΔP min"), ("dp_max_pa", "ΔP max"),
           ("success", "success"))
CRITERIA = ("reached_ceiling", "dp_in_band", "climb_ok", "no_abort")


def wilson_interval(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def _numeric_inputs(df: pd.DataFrame, meta: dict) -> dict[str, pd.Series]:
    """Input name -> numeric series (dates become day of year and local hour)."""
    out = {}
    for inp in meta.get("inputs", []):
        col = df.get(f"x.{inp['name']}")
        if col is None:
            continue
        if inp["dist"] == "date_range":
            t = pd.Series([x for x in col], index=df.index)
            out[f"{inp['name']} (day of year)"] = t.map(lambda x: x.timetuple().tm_yday if x is not None else np.nan)
            out[f"{inp['name']} (local hour)"] = t.map(lambda x: x.hour + x.minute / 60 if x is not None else np.nan)
        else:
            out[inp["name"]] = pd.to_numeric(col, errors="coerce")
    for f in meta.get("faults", []):
        col = df.get(f"fault.{f['name']}")
        if col is not None:
            out[f"fault {f['name']}"] = col.astype(float)
    return out


def _spearman(x: pd.Series, y: pd.Series) -> float | None:
    ok = x.notna() & y.notna()
    if ok.sum() < 3 or x[ok].nunique() < 2 or y[ok].nunique() < 2:
        return None  # undefined for a constant series
    return float(x[ok].corr(y[ok], method="spearman"))


def _stats(x: pd.Series) -> dict:
    x = pd.to_numeric(x, errors="coerce").dropna()
    if x.empty:
        return {"n": 0}
    q = np.percentile(x, [5, 50, 95])
    return {"n": int(len(x)), "min": float(x.min()), "p5": float(q[0]), "median": float(q[1]), "p95": float(q[2]),
            "max": float(x.max())}


def _sobol(df: pd.DataFrame, meta: dict) -> dict:
    """Indices from the complete Saltelli blocks: a design of N base samples starts with the design of
    any smaller N (same seed), so an interrupted campaign still yields the indices of its first k blocks."""
    names = [i["name"] for i in meta.get("inputs", [])] + [f["name"] for f in meta.get("faults", [])]
    d, n = len(names), meta["samples"]
    if meta.get("sampler") != "sobol":
        return {"skipped": "not a Sobol/Saltelli campaign"}
    have = set(int(i) for i in df.loc[df["status"] != "lost", "sample_index"])
    k = 0
    while k < n and all(j in have for j in range(k * (d + 2), (k + 1) * (d + 2))):
        k += 1
    if k < 2:
        return {"skipped": f"fewer than 2 complete Saltelli blocks of {d + 2} flights"}
    rows = df.set_index("sample_index").loc[list(range(k * (d + 2)))]
    out = {"base_samples": k, "flights": k * (d + 2)}
    for col, _label in OUTPUTS:
        y = pd.to_numeric(rows[col], errors="coerce").astype(float)
        note = None
        if col == "time_to_ceiling_s" and y.isna().any():  # never reached: censored at the flight limit
            note = f"{int(y.isna().sum())} flights never reached the ceiling: counted at max_sim_s"
            y = y.fillna(float(meta.get("max_sim_s", 43200.0)))
        if y.isna().any() or np.std(y) == 0:
            out[col] = {"skipped": "missing values" if y.isna().any() else "constant output"}
            continue
        res = sobol_indices(y.to_numpy(), d, seed=int(meta.get("seed", 0)))
        out[col] = {name: {key: res[key][j] for key in ("S1", "S1_conf", "ST", "ST_conf")}
                    for j, name in enumerate(names)}
        if note:
            out[col]["note"] = note
    return out


def _plots(df: pd.DataFrame, tracks: pd.DataFrame, xs: dict, sobol: dict, out: Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    ok = df[df["status"] == "ok"]
    fig, axes = plt.subplots(2, 3, figsize=(13, 7))
    for ax, (col, label, scale) in zip(axes.flat, METRICS):
        x = pd.to_numeric(ok[col], errors="coerce").dropna() * scale
        ax.hist(x, bins=max(5, min(40, int(np.sqrt(len(x))) + 1)) if len(x) else 5, color="tab:blue", alpha=0.8)
        ax.set_xlabel(label)
        ax.set_ylabel("flights")
    fig.suptitle(f"{len(ok)} completed flights")
    fig.tight_layout()
    fig.savefig(out / "histograms.png", dpi=90)
    plt.close(fig)
    files.append("histograms.png")
    if not tracks.empty:
        fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
        # Quantiles only where at least half the flights are still flying: past that, the few long flights
        # left (a runaway, a slow climb) would pass for the median of the campaign.
        n_flights = tracks["sample_index"].nunique()
        t_round = tracks["time_s"].round(3)
        alive = t_round.map(t_round.value_counts()) * 2 >= n_flights
        g = tracks[alive].groupby(t_round[alive])
        t_h = np.asarray(g.size().index) / 3600.0
        axes[0].set_title(f"{n_flights} flights; drawn while at least half of them are still flying")
        for ax, col, label in ((axes[0], "altitude_m", "altitude [m]"), (axes[1], "dp_pa", "ΔP [Pa]")):
            q = g[col].quantile([0.05, 0.5, 0.95]).unstack()
            ax.fill_between(t_h, q[0.05], q[0.95], alpha=0.3, label="5-95 %")
            ax.plot(t_h, q[0.5], label="median")
            ax.set_ylabel(label)
            ax.legend(loc="best")
        axes[1].set_xlabel("time [h]")
        fig.tight_layout()
        fig.savefig(out / "envelopes.png", dpi=90)
        plt.close(fig)
        files.append("envelopes.png")
    if xs:
        outs = [("time_to_ceiling_s", "time to ceiling [h]", 1 / 3600.0), ("dp_min_pa", "ΔP min [Pa]", 1.0),
                ("dp_max_pa", "ΔP max [Pa]", 1.0)]
        fig, axes = plt.subplots(len(outs), len(xs), figsize=(3.0 * len(xs) + 1, 2.6 * len(outs)), squeeze=False)
        colour = np.where(df["success"].astype(bool), "tab:green", "tab:red")
        for j, (name, x) in enumerate(xs.items()):
            for i, (col, label, scale) in enumerate(outs):
                y = pd.to_numeric(df[col], errors="coerce") * scale
                axes[i][j].scatter(x, y, s=10, c=colour)
                if i == len(outs) - 1:
                    axes[i][j].set_xlabel(name)
                if j == 0:
                    axes[i][j].set_ylabel(label)
        fig.suptitle("outcome against each input (green: success, red: failure)")
        fig.tight_layout()
        fig.savefig(out / "scatter.png", dpi=80)
        plt.close(fig)
        files.append("scatter.png")
    done = {k: v for k, v in sobol.items() if isinstance(v, dict) and "skipped" not in v and k in dict(OUTPUTS)}
    if done:
        fig, axes = plt.subplots(1, len(done), figsize=(4.2 * len(done), 4), squeeze=False)
        for ax, (col, res) in zip(axes[0], done.items()):
            names = [k for k in res if k != "note"]
            pos = np.arange(len(names))
            ax.bar(pos - 0.2, [res[k]["S1"] for k in names], 0.4, yerr=[res[k]["S1_conf"] for k in names],
                   label="first order S1")
            ax.bar(pos + 0.2, [res[k]["ST"] for k in names], 0.4, yerr=[res[k]["ST_conf"] for k in names],
                   label="total ST")
            ax.set_xticks(pos, names, rotation=45, ha="right")
            ax.set_title(dict(OUTPUTS)[col])
            ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        fig.savefig(out / "sobol.png", dpi=90)
        plt.close(fig)
        files.append("sobol.png")
    return files


def summarise(dir_: Path) -> tuple[dict, pd.DataFrame, pd.DataFrame, dict]:
    meta = load_meta(dir_)
    damaged: list[str] = []  # skipped parts: the summary names them, so no flight leaves the statistics unsaid
    df = read_flights(dir_, damaged)
    if df.empty:
        from campaign.spec import CampaignError

        raise CampaignError(f"{dir_}: no flights recorded yet" + (f" that can be read (damaged: {', '.join(damaged)})"
                                                                  if damaged else ""))
    df = df[df["campaign_hash"] == meta["hash"]].reset_index(drop=True)
    tracks = read_tracks(dir_, df, damaged)
    counted = df[df["status"] != "lost"]
    k, n = int(counted["success"].sum()), int(len(counted))
    lo, hi = wilson_interval(k, n)
    xs = _numeric_inputs(df, meta)
    spearman = {}
    for col, _ in OUTPUTS:
        y = pd.to_numeric(df[col], errors="coerce").astype(float)
        spearman[col] = {name: _spearman(x.astype(float), y) for name, x in xs.items()}
    summary = {
        "campaign": meta["name"], "hash": meta["hash"], "sampler": meta["sampler"], "samples": meta["samples"],
        "flights_planned": meta["flights"], "flights_recorded": int(len(df)),
        "flights_ok": int((df["status"] == "ok").sum()), "flights_error": int((df["status"] == "error").sum()),
        "flights_lost": int((df["status"] == "lost").sum()), "success_criteria": meta["success"],
        "success": {"k": k, "n": n, "rate": k / n if n else None, "wilson95": [lo, hi]},
        "criteria_pass_rate": {c: float(counted[c].astype(bool).mean()) for c in CRITERIA if c in counted and n},
        "metrics": {col: _stats(df.loc[df["status"] == "ok", col]) for col, _, _ in METRICS},
        "spearman": spearman, "sobol": _sobol(df, meta),
        "errors": sorted({str(e) for e in df.loc[df["status"] != "ok", "error"]})[:20],
        "flight_wall_s": _stats(df["wall_s"]),
        "damaged_parts": damaged,
    }
    return summary, df, tracks, xs


def _markdown(s: dict, files: list[str]) -> str:
    f = lambda x, p=4: "n/a" if x is None else f"{x:.{p}g}"  # noqa: E731
    sc = s["success"]
    lines = [f"# Campaign `{s['campaign']}` (hash {s['hash']})", "",
             f"{s['flights_recorded']} of {s['flights_planned']} flights recorded ({s['sampler']}, "
             f"{s['samples']} samples): {s['flights_ok']} ok, {s['flights_error']} errors, {s['flights_lost']} lost.", "",
             *([f"**Damaged result parts, not counted:** {', '.join(s['damaged_parts'])}; rerun `airship-campaign "
                "run` with this folder to fly their flights again.", ""] if s["damaged_parts"] else []),
             f"**Success: {sc['k']}/{sc['n']} = {f(sc['rate'], 3)}** (95 % Wilson interval "
             f"{sc['wilson95'][0]:.3f}–{sc['wilson95'][1]:.3f}); criteria: `{json.dumps(s['success_criteria'])}`.", "",
             "| criterion | pass rate |", "| --- | --- |"]
    lines += [f"| {c} | {v:.3f} |" for c, v in s["criteria_pass_rate"].items()]
    lines += ["", "| metric | n | min | 5 % | median | 95 % | max |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for col, st in s["metrics"].items():
        if st["n"]:
            lines.append(f"| {col} | {st['n']} | {f(st['min'])} | {f(st['p5'])} | {f(st['median'])} | "
                         f"{f(st['p95'])} | {f(st['max'])} |")
    if "base_samples" in s["sobol"]:
        lines += ["", f"Sobol indices from the first {s['sobol']['base_samples']} Saltelli base samples "
                      f"({s['sobol']['flights']} flights)."]
    for col, res in s["sobol"].items():
        if not isinstance(res, dict) or "skipped" in res:
            continue
        lines += ["", f"Sobol indices of `{col}` (± 95 % half-width){' — ' + res['note'] if 'note' in res else ''}:",
                  "", "| input | S1 | ST |", "| --- | --- | --- |"]
        lines += [f"| {k} | {v['S1']:.2f} ± {v['S1_conf']:.2f} | {v['ST']:.2f} ± {v['ST_conf']:.2f} |"
                  for k, v in res.items() if k != "note"]
    if isinstance(s["sobol"].get("skipped"), str):
        lines += ["", f"Sobol indices: {s['sobol']['skipped']}."]
    lines += ["", "Spearman rank correlation of each outcome with each input:", "",
              "| input | " + " | ".join(s["spearman"]) + " |", "| --- |" + " --- |" * len(s["spearman"])]
    names = list(next(iter(s["spearman"].values()), {}))
    for name in names:
        lines.append(f"| {name} | " + " | ".join(f(s["spearman"][c][name], 2) for c in s["spearman"]) + " |")
    if s["errors"]:
        lines += ["", "Errors recorded:", ""] + [f"- `{e}`" for e in s["errors"]]
    lines += [""] + [f"![{p}]({p})" for p in files]
    return "\n".join(lines) + "\n"


def write_report(dir_: Path, out: Path | None = None) -> Path:
    dir_ = Path(dir_)
    out = Path(out) if out is not None else dir_ / "report"
    summary, df, tracks, xs = summarise(dir_)  # refuses a folder that holds no campaign before anything is written
    out.mkdir(parents=True, exist_ok=True)
    files = _plots(df, tracks, xs, summary["sobol"], out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    (out / "summary.md").write_text(_markdown(summary, files))
    return out
