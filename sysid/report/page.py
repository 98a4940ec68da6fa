"""The report page of a study: tables, figures and what the numbers show, in plain words.

:func:`write_report` reads a results store and writes, under ``out``:

* ``<name>.md`` — the page;
* ``<name>_results.csv`` — the tidy results;
* ``<name>_table.md/.csv/.tex`` — wave × table × estimator, one-step and
  simulation side by side, with fit times;
* ``<name>_seed_table_<estimator>.md/.csv/.tex`` — the seed's Supplementary
  Table 2 layout, the seed's own numbers beside ours;
* ``figures/<name>_*.png``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sysid import __version__, markdown
from sysid._atomic import atomic_write_text
from sysid.plotting import data_key, save_cached
from sysid.report import figures
from sysid.report.tables import comparison_table, formatted, seed_table, wave_label, write_table
from sysid.study.config import PlantSpec
from sysid.study.runner import FREQS, REFERENCES
from sysid.study.store import ResultsStore

__all__ = ["write_report"]

CLASSICAL = ("arx", "rls", "kalman")


def _pick_study(db: ResultsStore, study: str | None) -> str:
    studies = db.studies()
    if study is None:
        if len(studies) != 1:
            raise ValueError(f"{db.path} holds studies {studies}; name one with study=")
        return studies[0]
    if study not in studies:
        raise ValueError(f"{db.path} holds no study {study!r}; studies: {studies}")
    return study


def _runs(db: ResultsStore, study: str) -> pd.DataFrame:
    runs = db.runs()
    runs = runs[runs["study"] == study].copy()
    for key, path in (
        ("plant", ("plant", "name")),
        ("protocol", ("protocol", "name")),
        ("estimator", ("estimator", "name")),
    ):
        runs[key] = runs["spec"].map(lambda s, p=path: s[p[0]][p[1]])
    for key in ("excitation", "snr_db", "seed"):
        runs[key] = runs["spec"].map(lambda s, k=key: s[k])
    return runs


def _median_table(cmp: pd.DataFrame) -> pd.DataFrame:
    med = cmp.groupby(["plant", "protocol", "estimator"], sort=False)["sim RMSE dB rel"].median()
    return med.unstack("estimator")


def _median(cmp: pd.DataFrame, plant: str, protocol: str, estimator: str) -> float:
    sel = cmp[
        (cmp["plant"] == plant) & (cmp["protocol"] == protocol) & (cmp["estimator"] == estimator)
    ]
    return float(np.nanmedian(sel["sim RMSE dB rel"])) if len(sel) else np.nan


def _findings(cmp: pd.DataFrame) -> list[str]:
    """Plain-words statements computed from the comparison table."""
    out = []
    seen: set[str] = set()
    for (plant, protocol), g in cmp.groupby(["plant", "protocol"], sort=False):
        piv = g.pivot_table(
            index=["wave", "table"], columns="estimator", values="sim RMSE dB rel", aggfunc="first"
        )
        classical = [c for c in CLASSICAL if c in piv]
        if "lstm" in piv and classical:
            best = piv[classical].min(axis=1)
            wins = int((best < piv["lstm"]).sum())
            winner = piv[classical].median().idxmin()
            lead = f"**{plant} plant, {protocol} protocol:** "
            if wins > len(piv) / 2:
                margin = float(np.nanmedian((piv["lstm"] - best)[best < piv["lstm"]]))
                text = (
                    f"a classical estimator beats the LSTM in simulation on {wins} of {len(piv)} "
                    f"wave-table pairs, by a median {margin:.1f} dB"
                )
            else:
                margin = float(np.nanmedian((best - piv["lstm"])[best >= piv["lstm"]]))
                text = (
                    f"the LSTM beats every classical estimator in simulation on {len(piv) - wins} "
                    f"of {len(piv)} wave-table pairs, by a median {margin:.1f} dB"
                )
            out.append(
                f"{lead}{text}; the best classical estimator is {winner.upper()} (median "
                f"{piv[winner].median():.1f} dB against the LSTM's {piv['lstm'].median():.1f} dB)."
            )
        if "identity" in piv and plant not in seen:
            seen.add(plant)
            ident = g[g["estimator"] == "identity"]
            out.append(
                f"The identity baseline ŷ = u on the {plant} plant correlates at "
                f"{ident['sim corr'].min():.3f}-{ident['sim corr'].max():.3f} with the measured "
                f"response, yet its error is only {ident['sim RMSE dB rel'].max():.1f} to "
                f"{ident['sim RMSE dB rel'].min():.1f} dB below the signal: correlation alone "
                "flatters."
            )
    one = cmp[cmp["estimator"].isin(CLASSICAL)]
    if len(one):
        gap = float(np.nanmedian(one["sim RMSE dB rel"] - one["1-step RMSE dB rel"]))
        out.append(
            "One-step prediction, which feeds the measured past outputs back, is a median "
            f"{gap:.1f} dB better than free-run simulation for the classical estimators: every "
            "number here says which it is, and a one-step figure must never be read as a "
            "simulation figure."
        )
    return out


def _explanations(cmp: pd.DataFrame, seed: str, others: list[str]) -> list[str]:
    """Why the rankings come out as they do, with the numbers that show it."""
    plants = list(dict.fromkeys(cmp["plant"]))
    out = []

    def has(plant: str, estimator: str) -> bool:
        return bool(((cmp["plant"] == plant) & (cmp["estimator"] == estimator)).any())

    lin = next((p for p in plants if has(p, "true model")), None)
    nonlin = next((p for p in plants if has(p, "linearised plant")), None)
    if lin is not None and has(lin, "arx") and has(lin, "lstm"):
        arx, lstm = _median(cmp, lin, seed, "arx"), _median(cmp, lin, seed, "lstm")
        out.append(
            f"On the {lin} plant with the seed's protocol, ARX reaches {arx:.0f} dB: the plant "
            "*is* a linear system close to what a low-order ARX model describes, and on "
            "noise-free data least squares finds that model in one solve. The LSTM "
            f"({lstm:.0f} dB) has to build a nearly linear filter out of saturating units from "
            "one half of one record; its error is set by its training, not by the data. RLS and "
            "the Kalman tracker estimate the same model but fall short of ARX: the regressor is "
            "ill-conditioned (see the warnings), so in its weakest directions the prior of the "
            "initial covariance still weighs against the data (a smaller δ brings RLS closer to "
            "ARX), and the recursions accumulate round-off that the batch QR solve avoids."
        )
    if nonlin is not None and lin is not None and has(nonlin, "arx") and has(nonlin, "lstm"):
        gap = _median(cmp, nonlin, seed, "linearised plant")
        arx_l, arx_n = _median(cmp, lin, seed, "arx"), _median(cmp, nonlin, seed, "arx")
        lstm_l, lstm_n = _median(cmp, lin, seed, "lstm"), _median(cmp, nonlin, seed, "lstm")
        out.append(
            f"On the {nonlin} plant the nonlinearity is small — the linearised plant predicts its "
            f"response to {gap:.0f} dB — but enough to bias least squares: ARX falls from "
            f"{arx_l:.0f} to {arx_n:.0f} dB, because an equation-error fit of an ill-conditioned "
            "model spends its freedom on explaining the mismatch, while the LSTM, trained on the "
            f"simulation error itself, loses little ({lstm_l:.0f} to {lstm_n:.0f} dB). Where a "
            "plant departs from the model class, the flexible output-error model pays off."
        )
    for other in others:
        if lin is None or not (has(lin, "arx") and has(lin, "lstm")):
            break
        arx, lstm = _median(cmp, lin, other, "arx"), _median(cmp, lin, other, "lstm")
        out.append(
            f"Trained on the designed input (`{other}`), ARX reaches {arx:.0f} dB on the {lin} "
            f"plant and the LSTM {lstm:.0f} dB: least squares weights its fit by the spectrum of "
            "the training input, which here spreads over the whole band, whereas the waves' test "
            "halves hold most of their energy at a few hertz; the seed's own protocol trains on a "
            "wave that looks like the tests."
        )
    return out


def write_report(
    store: str | Path | ResultsStore,
    out: str | Path = "reports",
    *,
    study: str | None = None,
    name: str | None = None,
) -> list[Path]:
    """Write the report of ``study`` from ``store`` under ``out``; return the paths written."""
    out = Path(out)
    figs = out / "figures"
    db = store if isinstance(store, ResultsStore) else ResultsStore(store)
    try:
        study = _pick_study(db, study)
        name = name or (f"{study}_reproduction" if study == "paper" else study)
        results = db.results(study)
        runs = _runs(db, study)
        paths = _write(db, results, runs, study, name, out, figs)
    finally:
        if not isinstance(store, ResultsStore):
            db.close()
    return paths


def _write(
    db: ResultsStore,
    results: pd.DataFrame,
    runs: pd.DataFrame,
    study: str,
    name: str,
    out: Path,
    figs: Path,
) -> list[Path]:
    paths: list[Path] = []
    tidy = out / f"{name}_results.csv"
    atomic_write_text(tidy, results.to_csv(index=False))
    paths.append(tidy)
    cmp = comparison_table(results)
    varying = [k for k in ("excitation", "snr_db", "seed") if cmp[k].nunique(dropna=False) > 1]
    shown_cmp = cmp.drop(columns=[k for k in ("excitation", "snr_db", "seed") if k not in varying])
    shown_cmp.insert(
        shown_cmp.columns.get_loc("wave") + 1, "wave name", shown_cmp["wave"].map(wave_label)
    )
    caption = (
        f"Study '{study}': test halves, free-run simulation (sim) and one-step prediction "
        "(1-step). RMSE dB rel = 20 log10(rms(e)/rms(y)); RMSE dB abs = 20 log10(rms(e)), "
        "y in m/s^2."
    )
    paths += write_table(shown_cmp, out / f"{name}_table", caption)

    first = runs.iloc[0]
    base = {"excitation": first["excitation"], "snr_db": first["snr_db"], "seed": first["seed"]}
    plants = list(dict.fromkeys(runs["plant"]))
    protocols = list(dict.fromkeys(runs["protocol"]))
    main_plant = next(
        (
            p
            for p in plants
            if runs[runs["plant"] == p]["spec"].iloc[0]["plant"]["kind"] == "linear"
        ),
        plants[0],
    )
    main_protocol = next(
        (p for p in protocols if runs[runs["protocol"] == p]["spec"].iloc[0]["protocol"]["train"]),
        protocols[0],
    )

    def run_of(estimator: str, plant: str = main_plant, protocol: str = main_protocol) -> Any:
        sel = runs[
            (runs["estimator"] == estimator)
            & (runs["plant"] == plant)
            & (runs["protocol"] == protocol)
        ]
        for k, v in base.items():
            same = [
                (x is None and v is None) or (x is not None and v is not None and x == v)
                for x in sel[k]
            ]
            sel = sel.loc[np.array(same, dtype=bool)]
        return sel.iloc[0] if len(sel) else None

    seed_tables = {}
    for est in ("lstm", "arx"):
        if run_of(est) is not None:
            st = seed_table(
                results[(results["excitation"] == base["excitation"])],
                est,
                main_plant,
                main_protocol,
            )
            seed_tables[est] = st
            paths += write_table(
                st,
                out / f"{name}_seed_table_{est}",
                f"Seed's Supplementary Table 2 layout: {est.upper()}, {main_plant} plant, "
                f"{main_protocol} protocol (simulation, test halves)",
            )

    # ------------------------------------------------------------ figures
    ident = run_of("identity")
    fig_paths: dict[str, Path] = {}
    if ident is not None:
        art = db.artifacts(ident["config_hash"])
        preds_by = {
            e: db.artifacts(r["config_hash"])
            for e in ("lstm", "arx")
            if (r := run_of(e)) is not None
        }
        waves = [k.split("/", 1)[1] for k in art if k.startswith("y/")]
        for wave in waves:
            y, t = art[f"y/{wave}"], art[f"t/{wave}"]
            preds = {e: a[f"sim/{wave}"] for e, a in preds_by.items() if f"sim/{wave}" in a}
            names = ("acc1", "acc2")[: y.shape[1]]
            key = data_key("overlay", wave, t, y, preds)
            fig_paths[f"overlay_{wave}"] = save_cached(
                lambda t=t, y=y, p=preds, w=wave, n=names: figures.overlay_figure(t, y, p, w, n),
                figs / f"{name}_{wave}_overlay.png",
                key,
            )
            fig_paths[f"spectrum_{wave}"] = save_cached(
                lambda t=t, y=y, p=preds, w=wave, n=names: figures.spectrum_figure(
                    float(t[1] - t[0]), y, p, w, n
                ),
                figs / f"{name}_{wave}_spectrum.png",
                data_key("spectrum", key),
            )
        models = {}
        for est in CLASSICAL:
            r = run_of(est)
            if r is not None:
                a = db.artifacts(r["config_hash"])
                if "G_real" in a:
                    models[est] = a["G_real"] + 1j * a["G_imag"]
        if models:
            spec = ident["spec"]
            plant = PlantSpec(**{**spec["plant"], "kind": "linear"}).build()
            true = plant.recorded_frequency_response(FREQS, spec["data"].get("dt", 0.01))
            fig_paths["bode"] = save_cached(
                lambda: figures.bode_figure(FREQS, true, models),
                figs / f"{name}_bode.png",
                data_key("bode", true, models),
            )
        hist = {}
        for est in ("rls", "kalman"):
            r = run_of(est)
            if r is not None:
                a = db.artifacts(r["config_hash"])
                if "theta_history" in a:
                    hist[est] = (a["time_history"], a["theta_history"], list(a["regressor_names"]))
        if hist:
            fig_paths["trajectories"] = save_cached(
                lambda: figures.trajectory_figure(hist),
                figs / f"{name}_trajectories.png",
                data_key("trajectories", {k: v[1] for k, v in hist.items()}),
            )
    curves = {}
    for _, r in runs[runs["estimator"] == "lstm"].iterrows():
        a = db.artifacts(r["config_hash"])
        if "train_loss" in a:
            curves[f"{r['plant']} plant, {r['protocol']} protocol"] = a["train_loss"]
    if curves:
        fig_paths["loss"] = save_cached(
            lambda: figures.loss_figure(curves),
            figs / f"{name}_lstm_loss.png",
            data_key("loss", curves),
        )
    paths += list(fig_paths.values())

    # --------------------------------------------------------------- page
    page = out / f"{name}.md"
    atomic_write_text(
        page,
        _page(
            study,
            name,
            results,
            runs,
            cmp,
            shown_cmp,
            seed_tables,
            fig_paths,
            out,
            main_plant,
            main_protocol,
        ),
    )
    paths.append(page)
    return paths


def _page(
    study,
    name,
    results,
    runs,
    cmp,
    shown_cmp,
    seed_tables,
    fig_paths,
    out,
    main_plant,
    main_protocol,
) -> str:
    def rel(p: Path) -> str:
        return str(p.relative_to(out))

    spec = runs.iloc[0]["spec"]
    data = spec["data"]
    estimators = [e for e in dict.fromkeys(runs["estimator"]) if e not in REFERENCES]
    references = [e for e in dict.fromkeys(runs["estimator"]) if e in REFERENCES]
    protocol_specs = {r["protocol"]: r["spec"]["protocol"] for _, r in runs.iterrows()}
    protocols = list(protocol_specs)
    proto_lines = []
    for pname, p in protocol_specs.items():
        if p["train"]:
            proto_lines.append(
                f"* `{pname}`: trained on the first half of {wave_label(p['train'])}"
            )
        else:
            settings = ", ".join(f"{k} = {v}" for k, v in p["settings"].items())
            proto_lines.append(
                f"* `{pname}`: trained on a designed identification input "
                f"({p['input']}; {settings})"
            )
    med = _median_table(cmp)
    med_md = markdown.table(med.reset_index(), "{:.1f}".format, index=False)
    notes = sorted({n for n in cmp["note"] if n})
    warn = sorted({w for ws in runs["warnings"] for w in ws})
    fit_times = runs.groupby("estimator", sort=False)["fit_seconds"].median()
    noise = ", ".join(dict.fromkeys("none" if s is None else f"{s} dB SNR" for s in runs["snr_db"]))
    lines = [
        f"# Study `{study}`: every estimator on the same dual-table datasets",
        "",
        f"Generated by `sysid report` / `sysid reproduce` (shaketable-sysid {__version__}) from "
        "the "
        f"results store; the tidy results are in [`{name}_results.csv`]({name}_results.csv).",
        "",
        "## Set-up",
        "",
        f"* waves: {', '.join(wave_label(w) for w in spec['waves'])} — the seed's Wenchuan and "
        "Taft "
        "records are not obtainable here; the stand-ins are named as such in every table;",
        f"* plants: {', '.join(f'`{p}`' for p in dict.fromkeys(runs['plant']))}; excitation: "
        f"{', '.join(dict.fromkeys(map(str, runs['excitation'])))}; noise: "
        f"{noise}; "
        f"seeds: {', '.join(map(str, dict.fromkeys(runs['seed'])))};",
        f"* sampling: dt = {data.get('dt', 0.01)} s, {data.get('duration', 40.0):g} s per wave, "
        f"split at {data.get('split', 0.5)} (the seed's sampling statements contradict each other; "
        "these are the settings used);",
        f"* estimators: {', '.join(f'`{e}`' for e in estimators)}; references: "
        f"{', '.join(f'`{e}`' for e in references)} (`identity` is ŷ = u; `true model` is the "
        "linear plant's own response; `linearised plant` is the linear model with the nonlinear "
        "plant's parameters);",
        *proto_lines,
        "",
        "Every estimator is tested on the second half of every wave. **sim** = free-run "
        "simulation from the inputs (measured outputs used only in the initial window); "
        "**1-step** = one-step-ahead prediction. **RMSE dB rel** = 20·log10(rms(e)/rms(y)); "
        "**RMSE dB abs** = 20·log10(rms(e)) with y in m/s².",
        "",
        "## What the numbers show",
        "",
        *[f"* {s}" for s in _findings(cmp)],
        *[
            f"* {s}"
            for s in _explanations(cmp, main_protocol, [p for p in protocols if p != main_protocol])
        ],
        "",
        "Median simulation RMSE (dB rel) over the waves and tables:",
        "",
        med_md,
        "",
        "Median fit time per run: "
        + ", ".join(f"{e} {t:.3g} s" for e, t in fit_times.items())
        + ".",
        "",
        "## The seed's Supplementary Table 2, side by side",
        "",
        f"{main_plant} plant, {main_protocol} protocol, free-run simulation of the test halves. "
        "The seed does not define its RMSE in dB; its numbers compare most closely with the "
        "absolute form.",
        "",
    ]
    for est, st in seed_tables.items():
        lines += [
            f"**{est.upper()}** ([csv]({name}_seed_table_{est}.csv), "
            f"[LaTeX]({name}_seed_table_{est}.tex))",
            "",
            markdown.table(formatted(st), index=False),
            "",
        ]
    lines += [
        "## All results",
        "",
        f"Also as [CSV]({name}_table.csv) and [LaTeX]({name}_table.tex).",
        "",
        markdown.table(formatted(shown_cmp), index=False),
        "",
    ]
    if notes:
        lines += ["Notes on runs: " + "; ".join(notes) + ".", ""]
    if warn:
        lines += ["Warnings raised during the runs:", "", *[f"* {w}" for w in warn], ""]
    lines += ["## Figures", ""]
    for key, p in fig_paths.items():
        title = key.replace("_", " ")
        for w in ("elcentro", "chichi", "kobe", "artificial"):
            title = title.replace(w, wave_label(w))
        lines += [f"![{title}]({rel(p)})", ""]
    return "\n".join(lines)
