"""The ``sysid`` command line.

``sysid fit --estimator arx --data run.npz --na 4 --nb 4 --nk 1 [--split 0.5]``
    Fit an estimator to a data file (``.npz``, ``.csv``, ``.mat``) and print
    its summary and metrics, one-step and simulation side by side. Options the
    command does not know are the estimator's hyperparameters (``--na 4``);
    values are read as Python literals where they parse (``--na "[[2,1],[1,2]]"``).
``sysid estimators``
    List the estimators the registry can make, with their parameters.
``sysid waves list`` / ``sysid waves show WAVE [--plot FILE]``
    The paper waves and shipped records; one wave's or record file's figures
    and response spectrum.
``sysid simulate --wave WAVE --plant KIND --out FILE``
    Simulate a registered plant (``linear``, ``nonlinear``, ...) under a wave
    and save the IOData. ``WAVE`` is one naming scheme everywhere
    (:func:`sysid.waves.resolve`): a paper wave (``kobe``), a shipped record
    (``kobe-nis090``) or a record file (``--second``, ``--units``,
    ``--record-dt`` for files).
``sysid replicate --plant realistic --wave elcentro --model measured``
    Identify a table, then iterate its drive signals until it replicates a
    wave: see :mod:`sysid.cli_replicate`.
``sysid study run CONFIG [--store DB] [--n-jobs N] [--scheduler ADDRESS]``
    Run a comparative study; runs already in the store are skipped.
``sysid results list|export OUT [--store DB]``
    The runs in a results store; the tidy results as CSV or Parquet.
``sysid report RESULTS [--out DIR]``
    Tables, figures and the report page of a study from its store.
``sysid reproduce [--out DIR] [--parts paper,plant,...]``
    The main job, every registered report part: see :mod:`sysid.reproduce`.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sqlite3
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from sysid import defaults
from sysid.cli_arguments import (
    check_second,
    estimator_params,
    n_jobs,
    positive_float,
    record_arguments,
    wave_options,
)
from sysid.defaults import MODES

if TYPE_CHECKING:
    from typing import TypeAlias

    from sysid.data import IOData

    #: A parser's table of sub-commands, what ``add_subparsers`` returns (argparse names it
    #: privately only).
    _Commands: TypeAlias = "argparse._SubParsersAction[_Parser]"

__all__ = ["main"]


def _split_value(text: str) -> float | int:
    """``--split``: a fraction in (0, 1), or a whole number of samples (as ``IOData.split``)."""
    value = float(text)
    if value >= 1 and value.is_integer():
        return int(value)
    return value


def _load(path: str, args: argparse.Namespace) -> IOData:
    from sysid.data import IOData

    options: dict[str, Any] = {}
    if args.inputs:
        options["inputs"] = args.inputs.split(",")
    if args.outputs:
        options["outputs"] = args.outputs.split(",")
    if args.dt is not None:
        options["dt"] = args.dt
    return IOData.load(path, **options)


def _cmd_fit(args: argparse.Namespace, extra: Sequence[str]) -> int:
    import pandas as pd

    from sysid import registry

    params = estimator_params(extra)
    est = registry.create(args.estimator, **params)
    if isinstance(args.split, int) and args.split < 2:
        raise ValueError(_one_sample(args.split, args.split, None))
    data = _load(args.data, args)
    if args.test:
        train, test, where = data, _load(args.test, args), f"test file {args.test}"
    elif args.split is not None:
        train, test = data.split(args.split)
        if min(len(train), len(test)) < 2:  # refused before the fit (and its warnings)
            raise ValueError(_one_sample(args.split, len(train), len(test)))
        where = f"the last {len(test)} samples (split at {args.split})"
    else:
        train, test, where = data, data, "the estimation data themselves (no --split or --test)"
    est.fit(train)
    print(f"{est!r} fitted on {len(train)} samples of {args.data}")
    if hasattr(est, "summary"):
        print(est.summary())
    tables = [est.score_table(test, horizon=h) for h in (1, None)]
    table = pd.concat(tables).reset_index().set_index(["output", "mode"]).sort_index()
    print()
    print(f"Metrics on {where}:")
    print(
        "  rmse_db = 20 log10(rms(e)/rms(y)) (relative); rmse_db_abs = 20 log10(rms(e)) (re 1 unit)"
    )
    with pd.option_context("display.width", 120, "display.max_columns", 20):
        print(table.to_string(float_format=lambda v: f"{v:.6g}"))
    return 0


def _one_sample(split: float | int, train: int, test: int | None) -> str:
    """The error of a ``--split`` that leaves a part of one sample."""
    parts = f"{train} sample(s) to fit on" + ("" if test is None else f" and {test} to score")
    return (
        f"--split {split} leaves {parts}: each part needs more than one; --split takes a "
        "fraction in (0, 1) (0.5) or the index of the first test sample (2000)"
    )


def _cmd_estimators(args: argparse.Namespace, extra: Sequence[str]) -> int:
    from sysid import registry

    for name in registry.available():
        where, params = registry.signature_of(name)
        shown = ", ".join(p if d is None else f"{p}={d}" for p, d in params)
        print(f"{name:<13} {where}({shown})")
    return 0


def _cmd_plants(args: argparse.Namespace, extra: Sequence[str]) -> int:
    from sysid import registry

    names = registry.available_plants()
    width = max((len(n) for n in names), default=0)
    for name in names:
        options = registry.plant_options(name)
        shown = "any options" if options is None else ", ".join(options)
        print(f"{name:<{width}} {registry.PLANTS.provider(name)}({shown})")
        if args.modes:
            print(f"{'':<{width}} {_plant_modes(name, args.dt)}")
    return 0


def _plant_modes(name: str, dt: float) -> str:
    """A plant's true specimen modes below 20 Hz (and below Nyquist) in words."""
    from sysid import registry

    try:
        plant = registry.create_plant(name)
    except TypeError as exc:
        return f"true modes: not shown (the plant needs options: {exc})"
    try:
        modes = plant.true_modes(dt, plant.output_names, (0.0, min(20.0, 0.45 / dt)))
    except ValueError as exc:
        return f"true modes: not shown ({exc})"
    if modes is None:
        return "true modes: not known to this plant"
    if not modes:
        return "true modes: none below 20 Hz"
    return "true modes: " + "; ".join(m.describe() for m in modes)


def _cmd_reproduce(args: argparse.Namespace, extra: Sequence[str]) -> int:
    from sysid import reproduce

    parts = tuple(args.parts.split(",")) if args.parts else None

    def said(part: str, paths: list[Path], reused: bool) -> None:
        if reused:
            print(f"{part}: unchanged since it was written ({len(paths)} files; --force rewrites)")
        else:
            for p in paths:
                print(f"wrote {p}")

    reproduce.run(
        out=args.out,
        parts=parts,
        config=args.config,
        store=args.store,
        n_jobs=args.n_jobs,
        progress=not args.no_progress,
        force=args.force,
        on_part=said,
    )
    return 0


def _cmd_study_run(args: argparse.Namespace, extra: Sequence[str]) -> int:
    from sysid.study import load_config, run_study
    from sysid.study.claims import CLAIM_EXPIRY_S

    cfg = load_config(args.config)
    results = run_study(
        cfg, args.store, n_jobs=args.n_jobs, scheduler=args.scheduler,
        progress=not args.no_progress, retry_failed=args.retry_failed,
    )  # fmt: skip
    runs, executed = results.attrs["runs"], results.attrs["executed"]
    elsewhere = results.attrs.get("claimed_elsewhere", [])
    stored = runs - executed - len(elsewhere)
    print(
        f"study {cfg.name!r}: {runs} runs in {args.store} ({executed} executed now, "
        f"{stored} from the store"
        + (f", {len(elsewhere)} claimed by another process" if elsewhere else "")
        + f"), {len(results)} result rows"
    )
    if elsewhere:
        print(
            f"{len(elsewhere)} runs are being run by another process on this store; "
            "run again when it has finished to report them (a claim expires "
            f"{CLAIM_EXPIRY_S / 3600:g} h after its owner's last stored run; 'sysid results claims "
            f"--store {args.store}' lists them, --release drops them by hand)"
        )
    failed = results.attrs.get("failed", [])
    if failed:
        print(
            f"{len(failed)} runs failed (see 'sysid results list --store {args.store}'; "
            "--retry-failed runs them again)"
        )
    return 0


def _cmd_results(args: argparse.Namespace, extra: Sequence[str]) -> int:
    from sysid.study import ResultsStore

    if args.results_command == "claims":
        return _claims(args)
    partial = args.results_command == "list" or args.partial
    if args.results_command == "export":
        from sysid._paths import check_output

        check_output(args.out, "export file")  # before the store is read
    with ResultsStore(args.store, create=False, partial=partial) as db:
        if args.results_command == "list":
            return _list(db)
        said = [  # everything read before anything is written
            f"sysid results: warning: {held.text()}"
            for study in ([args.study] if args.study else db.studies())
            if not (held := db.completeness(study)).complete
        ]
        path = db.export(args.out, study=args.study)
        print(f"wrote {path}")
        _left_out(db, args.study, "export")
        for line in said:
            print(line, file=sys.stderr)
    return 0


def _list(db: Any) -> int:
    """``results list``: the runs the store vouches for, then each one it refuses (exit 1)."""
    import pandas as pd

    runs, refused = db.runs(), db.refused()
    held = [db.completeness(study).text() for study in db.studies()]  # read before any print
    if not runs and not refused:
        print(f"{db.path}: no runs")
        return 0
    rows = [
        {"study": r.study, "plant": r.spec.plant.name, "protocol": r.spec.protocol.name,
         "estimator": r.spec.name, "seed": r.spec.seed, "fit s": round(r.fit_seconds, 3),
         "status": r.record.status, "hash": r.config_hash}
        for r in runs
    ] + [
        {"study": r.study, "plant": "", "protocol": "", "estimator": r.label or "?", "seed": "",
         "fit s": "", "status": "REFUSED", "hash": r.config_hash}
        for r in refused
    ]  # fmt: skip
    print(pd.DataFrame(rows).to_string(index=False))
    for run in runs:
        if run.failed:
            print(f"failed {run.config_hash}: {run.record.error or ''}")
    for r in refused:
        print(f"REFUSED {r.config_hash}: {r.reason}")
    for line in held:
        print(line)
    if refused:
        print(
            f"sysid results: error: {db.path}: {len(refused)} stored run(s) do not match their "
            "digest (listed REFUSED above); reports and exports leave them out only when asked "
            "(--partial); `sysid study run` runs them again",
            file=sys.stderr,
        )
        return 1
    return 0


def _left_out(db: Any, study: str | None, what: str) -> None:
    """A line on stderr naming the runs a ``--partial`` read left out."""
    refused = db.refused(study)
    if refused:
        print(
            f"sysid {what}: warning: {len(refused)} stored run(s) that do not match their digest "
            "were left out: " + "; ".join(r.text() for r in refused),
            file=sys.stderr,
        )


def _claims(args: argparse.Namespace) -> int:
    """``results claims``: list the store's claims; ``--release`` drops them all."""
    from sysid.study import ResultsStore
    from sysid.study.claims import CLAIM_EXPIRY_S

    with ResultsStore(args.store, create=False):
        pass  # a store it is (a reading open): an empty file is refused, never made one
    with ResultsStore(args.store, create=args.release) as db:  # read-only unless releasing
        table = db.claims()
        if table.empty:
            print(f"{args.store}: no claims")
            return 0
        print(table.to_string(index=False))
        if args.release:
            print(f"released {db.release_all()} claims")
        else:
            print(f"(a claim expires {CLAIM_EXPIRY_S / 3600:g} h after its owner's last stored "
                  "run; --release drops them now, when no study runs on this store)")  # fmt: skip
    return 0


def _cmd_report(args: argparse.Namespace, extra: Sequence[str]) -> int:
    runs = study = None
    if args.config:
        from sysid.study import expand, load_config

        cfg = load_config(args.config)
        runs, study = [s.hash for s in expand(cfg)], cfg.name
        if args.study is not None and args.study != cfg.name:
            raise ValueError(f"--study {args.study!r} is not {args.config}'s study {cfg.name!r}")
    study = args.study if args.study is not None else study
    if args.part:
        from sysid.registry import REPORTS
        from sysid.reproduce import StudyPart

        part = REPORTS.get(args.part)
        if not isinstance(part, StudyPart):
            raise ValueError(f"report part {args.part!r} is a scenario report, not a study's")
        paths = part.write(
            args.results, args.out, runs=runs, study=study, figure_format=args.format,
            partial=args.partial,
        )  # fmt: skip
    else:
        from sysid.report import write_report

        paths = write_report(
            args.results, args.out, study=study, runs=runs, figure_format=args.format,
            partial=args.partial,
        )  # fmt: skip
    for p in paths:
        print(f"wrote {p}")
    return 0


def _cmd_waves_list(args: argparse.Namespace, extra: Sequence[str]) -> int:
    import pandas as pd

    from sysid import waves

    rows = []
    for name in waves.available():
        g = waves.load(name)
        rows.append(
            {
                "name": name,
                "event": g.meta["event"],
                "station": g.meta["station"],
                "component": g.meta["component"],
                "dt_s": g.dt,
                "npts": g.npts,
                "duration_s": g.duration,
                "pga_g": round(g.pga_g, 4),
            }
        )
    print(pd.DataFrame(rows).to_string(index=False))
    print("\nPaper waves (two components each; any name above or a record file works too):")
    for key, spec in waves.PAPER_WAVES.items():
        parts = " + ".join(spec.records) if spec.records else "generated per dataset"
        print(f"  {key:<12} {spec.label} ({parts})")
    print(
        "\nSources and licences: sysid/waves/data/PROVENANCE.md. Chi-Chi TCU045 stands in for "
        "Wenchuan 2008 and Kobe Nishi-Akashi for Taft 1952 in the paper datasets."
    )
    return 0


def _cmd_waves_show(args: argparse.Namespace, extra: Sequence[str]) -> int:
    import numpy as np

    from sysid import plot, waves
    from sysid._paths import check_output

    if args.plot:  # its folder takes files, in a figure format: refused now, not at the end
        check_output(args.plot, "--plot")
        plot.figure_format(args.plot)
    source = waves.resolve(args.name, **wave_options(args))
    if source.first is None:
        raise ValueError(
            f"{args.name!r} is the artificial wave, generated per dataset: no record to show"
        )
    g = source.first
    out = args.plot or f"{waves.check_name(g.name)}_spectrum.png"
    if not args.plot:  # the default file too, before the summary is printed
        check_output(out, "spectrum plot (--plot)")
    print(repr(g))
    for key in ("event", "station", "component", "rsn", "source_file", "units", "licence"):
        if g.meta.get(key) is not None:
            print(f"  {key:<12} {g.meta.get(key)}")
    if source.second is not None:
        print(f"  {'second':<12} {source.second!r}")
    print(f"  {'PGV':<12} {np.max(np.abs(g.velocity())):.4g} m/s")
    print(f"  {'PGD':<12} {np.max(np.abs(g.displacement())):.4g} m (uncorrected integration)")
    periods = np.logspace(np.log10(max(0.02, 2.5 * g.dt)), np.log10(6.0), 120)
    spec = g.response_spectrum(periods, damping=0.05)
    plot.save(plot.response_spectrum_plot(g, spec), out, dpi=110)
    print(
        f"  spectrum     peak PSA {spec.psa_g.max():.4g} g at "
        f"T = {periods[spec.psa_g.argmax()]:.3g} s;"
        f" plot written to {out}"
    )
    return 0


def _cmd_simulate(args: argparse.Namespace, extra: Sequence[str]) -> int:
    from sysid import experiments, registry, waves
    from sysid._paths import check_output
    from sysid.fileio import saved_format

    check_second(args)  # a second record the mode would ignore: refused before any work
    options = {"clip": True} if args.clip else {}
    plant = registry.create_plant(args.plant, **options)
    cfg = experiments.DatasetConfig(
        dt=args.dt,
        duration=args.duration,
        pad=args.pad,
        mode=args.mode,
        pga=args.pga,
        snr_db=args.snr,
        seed=args.seed,
    )
    if args.no_band_limit:
        cfg = dataclasses.replace(cfg, highpass_hz=None, lowpass_hz=None)
    source = waves.resolve(args.wave, **wave_options(args))
    check_output(args.out, "--out")  # before the simulation, as its format
    saved_format(args.out)
    data = experiments.simulate_wave(plant, source, cfg, meta={"plant_kind": args.plant})
    path = data.save(args.out)
    padded = float(data.meta.get("padded_s", 0.0))  # the window ran past the record's end
    pad_note = (
        f"\n  note: the record ends {padded:g} s before the {cfg.duration:g} s window from "
        f"{data.meta['window_start_s']:g} s does: its last {padded:g} s are zeros (padded)"
        if padded
        else ""
    )
    print(
        f"{data!r}\n  wave {data.meta['label']}"
        + (f" (stand-in for {data.meta['stands_in_for']})" if data.meta["stands_in_for"] else "")
        + f", {args.plant} plant, mode {args.mode}, "
        + f"reference PGA {data.meta['reference_pga_g']:.3f} g"
        + _band_note(data.meta, cfg, args)
        + pad_note
        + f"\nwrote {path}"
    )
    return 0


def _band_note(meta: dict[str, Any], cfg: Any, args: argparse.Namespace) -> str:
    """A line when the table's band limits changed the record's PGA by more than 2 %."""
    record, reference = float(meta.get("record_pga_g", 0.0)), float(meta["reference_pga_g"])
    if args.pga is not None or args.no_band_limit or not record:
        return ""
    if abs(reference - record) <= 0.02 * record:
        return ""
    band = f"{cfg.highpass_hz or 0:g}-{cfg.lowpass or 0.5 / cfg.dt:g} Hz"
    return (
        f"\n  note: the record's PGA over this window is {record:.3f} g; the table's band "
        f"({band}) gives {reference:.3f} g at the reference (--no-band-limit keeps the "
        "record's whole band; --pga sets the peak)"
    )


class _Parser(argparse.ArgumentParser):
    """argparse's parser, but a usage error is one line (the usage is in ``--help``)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``sysid`` parser: its sub-commands in the order ``--help`` lists them."""
    parser = _Parser(
        prog="sysid", description="System identification of earthquake-simulation shaking tables."
    )
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_fit(sub)
    _add_listings(sub)
    _add_waves(sub)
    _add_simulate(sub)
    from sysid import cli_replicate

    cli_replicate.add_parser(sub)
    _add_study(sub)
    _add_results(sub)
    _add_report(sub)
    _add_reproduce(sub)
    return parser


def _add_fit(sub: _Commands) -> None:
    """``sysid fit``: its options, and the estimator's hyperparameters as unknown ones."""
    fit = sub.add_parser(
        "fit",
        help="fit an estimator to a data file and print its summary and metrics",
        description="Fit an estimator; unknown --options are the estimator's hyperparameters.",
    )
    # the help does not list the registry: a broken plugin must not stop --version or --help
    fit.add_argument("--estimator", required=True, help="its name (`sysid estimators` lists them)")
    fit.add_argument("--data", required=True, help="IOData file: .npz, .csv or .mat")
    fit.add_argument(
        "--split",
        type=_split_value,
        default=None,
        help="fit on this fraction (0.5) or on the samples before index N (2000); score the rest",
    )
    fit.add_argument("--test", default=None, help="score on this data file instead")
    fit.add_argument(
        "--inputs", default=None, help="input columns of a foreign CSV, comma-separated"
    )
    fit.add_argument(
        "--outputs", default=None, help="output columns of a foreign CSV, comma-separated"
    )
    fit.add_argument(
        "--dt", type=positive_float, default=None, help="sample interval (s) of a foreign CSV"
    )
    fit.set_defaults(func=_cmd_fit, extra_ok=True)


def _add_listings(sub: _Commands) -> None:
    """``sysid estimators`` and ``sysid plants``: what the registries can make."""
    est = sub.add_parser("estimators", help="list the available estimators and their parameters")
    est.set_defaults(func=_cmd_estimators, extra_ok=False)

    pla = sub.add_parser("plants", help="list the available plants and their options")
    pla.add_argument(
        "--modes",
        action="store_true",
        help="build each plant and print its specimen's true modes below 20 Hz",
    )
    pla.add_argument(
        "--dt",
        type=float,
        default=0.01,
        help="sample interval of the data the modes are given for (default 0.01 s)",
    )
    pla.set_defaults(func=_cmd_plants, extra_ok=False)


def _add_waves(sub: _Commands) -> None:
    """``sysid waves list`` and ``sysid waves show``."""
    wav = sub.add_parser("waves", help="the shipped earthquake records")
    wsub = wav.add_subparsers(dest="waves_command", required=True, metavar="WHAT")
    wl = wsub.add_parser("list", help="list the records with dt, length and PGA")
    wl.set_defaults(func=_cmd_waves_list, extra_ok=False)
    ws = wsub.add_parser("show", help="one record: dt, duration, PGA and a response-spectrum plot")
    ws.add_argument(
        "name", help="a paper wave, a shipped record (see 'sysid waves list') or a file"
    )
    record_arguments(ws, second=True)
    ws.add_argument(
        "--plot", default=None, help="PNG file for the spectrum (default NAME_spectrum.png)"
    )
    ws.set_defaults(func=_cmd_waves_show, extra_ok=False)


def _add_simulate(sub: _Commands) -> None:
    """``sysid simulate``: a plant under a wave, saved as IOData."""
    sim = sub.add_parser("simulate", help="simulate a plant under a paper wave and save the data")
    sim.add_argument(
        "--wave",
        required=True,
        help="a paper wave (elcentro, chichi, kobe, artificial), a shipped record "
        "(kobe-nis090, ...) or a record file (AT2, CSV, text)",
    )
    record_arguments(sim, second=True)
    sim.add_argument(
        "--plant", default="linear", help="a registered plant (see 'sysid plants'; default linear)"
    )
    sim.add_argument("--out", required=True, help="output IOData file (.npz, .csv or .mat)")
    sim.add_argument("--mode", choices=list(MODES), default="delayed")
    sim.add_argument(
        "--dt", type=float, default=defaults.DT, help=f"sample interval, s (default {defaults.DT})"
    )
    sim.add_argument(
        "--duration",
        type=float,
        default=defaults.DURATION_S,
        help=f"record length, s (default {defaults.DURATION_S:g}; no longer than the record "
        "unless --pad)",
    )
    sim.add_argument(
        "--pad", action="store_true",
        help="zero-pad a record shorter than --duration (default: such a duration is refused)",
    )  # fmt: skip
    sim.add_argument("--pga", type=float, default=None, help="scale the references to this PGA, g")
    sim.add_argument(
        "--no-band-limit", action="store_true",
        help="keep the record's whole band (no high-pass and low-pass of the table's references)",
    )  # fmt: skip
    sim.add_argument("--snr", type=float, default=None, help="measurement noise SNR, dB")
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument(
        "--clip", action="store_true", help="nonlinear plant: stop at the stroke limits"
    )
    sim.set_defaults(func=_cmd_simulate, extra_ok=False)


def _add_study(sub: _Commands) -> None:
    """``sysid study run``: a comparative study into a results store."""
    study = sub.add_parser("study", help="comparative studies")
    ssub = study.add_subparsers(dest="study_command", required=True, metavar="WHAT")
    srun = ssub.add_parser("run", help="run a study from a TOML configuration")
    srun.add_argument("config", help="study configuration (.toml)")
    srun.add_argument("--store", default="results/study.sqlite", help="results store (SQLite)")
    srun.add_argument(
        "--n-jobs", type=n_jobs, default=None, metavar="N",
        help="worker processes, or -1 for one per core (default: config)",
    )  # fmt: skip
    srun.add_argument(
        "--scheduler", default=None, help="Dask scheduler address, e.g. tcp://host:8786"
    )
    srun.add_argument("--no-progress", action="store_true", help="no progress bar")
    srun.add_argument(
        "--retry-failed", action="store_true", help="run again the runs stored as failed"
    )
    _numerics_flag(srun)
    srun.set_defaults(func=_cmd_study_run, extra_ok=False)


def _add_results(sub: _Commands) -> None:
    """``sysid results list``, ``export`` and ``claims``."""
    res = sub.add_parser("results", help="list or export a results store")
    rsub = res.add_subparsers(dest="results_command", required=True, metavar="WHAT")
    rl = rsub.add_parser("list", help="the runs in the store")
    rl.add_argument("--store", default="results/study.sqlite")
    rl.set_defaults(func=_cmd_results, extra_ok=False)
    rx = rsub.add_parser("export", help="write the tidy results to .csv or .parquet")
    rx.add_argument("out", help="output file (.csv or .parquet)")
    rx.add_argument("--store", default="results/study.sqlite")
    rx.add_argument("--study", default=None, help="only this study")
    rx.add_argument(
        "--partial", action="store_true",
        help="export the runs the store vouches for, leaving out (and naming) any whose rows do "
        "not match their digest",
    )  # fmt: skip
    rx.set_defaults(func=_cmd_results, extra_ok=False)
    rc = rsub.add_parser("claims", help="the runs claimed by study processes (--release: drop)")
    rc.add_argument("--store", default="results/study.sqlite")
    rc.add_argument("--release", action="store_true", help="drop every claim")
    rc.set_defaults(func=_cmd_results, extra_ok=False)


def _add_report(sub: _Commands) -> None:
    """``sysid report``: a study's report from its results store."""
    rpt = sub.add_parser("report", help="write the report of a study from its results store")
    rpt.add_argument("results", help="results store (SQLite)")
    rpt.add_argument("--out", default="reports", help="output folder (default: reports)")
    rpt.add_argument("--study", default=None, help="the study (when the store holds several)")
    rpt.add_argument(
        "--config",
        default=None,
        help="report only the runs of this study configuration (after a config edit, the store "
        "also holds the earlier runs)",
    )
    rpt.add_argument(
        "--part",
        default=None,
        help="report it as this registered study part does (its name and sections: paper)",
    )
    rpt.add_argument(
        "--format", default="png", choices=["png", "svg", "pdf"], help="figure format (default png)"
    )
    rpt.add_argument(
        "--partial", action="store_true",
        help="report a study the store holds only in part (runs missing, still running, or "
        "refused: their rows do not match their digest); the report says so at its top",
    )  # fmt: skip
    _numerics_flag(rpt)
    rpt.set_defaults(func=_cmd_report, extra_ok=False)


def _add_reproduce(sub: _Commands) -> None:
    """``sysid reproduce``: the main job, every registered report part."""
    rep = sub.add_parser(
        "reproduce", help="run the main job (every registered report part) and write its reports"
    )
    rep.add_argument("--out", default="reports", help="output folder (default: reports)")
    rep.add_argument(
        "--store", default="results/paper.sqlite", help="results store of the study parts"
    )
    rep.add_argument(
        "--config",
        default=None,
        help="a study configuration in place of the study part's (one study part only)",
    )
    rep.add_argument(
        "--n-jobs", type=n_jobs, default=None, metavar="N",
        help="worker processes, or -1 for one per core (default: config)",
    )  # fmt: skip
    rep.add_argument(
        "--parts",
        default=None,
        help="comma-separated subset of the registered report parts: paper,plant,synthetic,...",
    )
    rep.add_argument("--no-progress", action="store_true", help="no progress bar")
    rep.add_argument(
        "--force", action="store_true", help="write every part again, even when unchanged"
    )
    _numerics_flag(rep)
    rep.set_defaults(func=_cmd_reproduce, extra_ok=False)


def _numerics_flag(parser: argparse.ArgumentParser) -> None:
    """``--native-numerics``; without it the command runs with pinned numerics (sysid.numerics)."""
    parser.add_argument(
        "--native-numerics",
        action="store_true",
        help="use the numerical libraries' code for this processor (default: the pinned AVX2 "
        "code paths, the same numbers on every x86-64 machine: see sysid.numerics)",
    )
    parser.set_defaults(pin_numerics=True)


def _version() -> str:
    from sysid import __version__

    return f"shaketable-sysid {__version__}"


def _warning_line(command: str) -> Any:
    """A ``warnings.showwarning`` that prints ``sysid <command>: warning: <message>``: one line,
    without the source file and line a person at the command line cannot act on."""

    def show(message: Warning | str, category: type[Warning], *_: Any, **__: Any) -> None:
        text = " ".join(str(message).split())
        print(f"sysid {command}: warning: {text}", file=sys.stderr)

    return show


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sysid`` console script."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and not args.extra_ok:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    if argv is None and getattr(args, "pin_numerics", False) and not args.native_numerics:
        from sysid import numerics

        numerics.ensure_pinned(sys.argv[1:])  # starts the command again, pinned
    terminated: list[int] = []
    previous = _stop_on_sigterm(terminated)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _warning_line(args.command)
            return args.func(args, extra)
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM (_stop_on_sigterm): one line
        text = " ".join(str(exc).split()) or _interrupted_line(args)
        print(f"sysid {args.command}: {text}", file=sys.stderr)
        return 143 if terminated else 130
    except (
        ValueError, TypeError, OSError, ImportError, RuntimeError, KeyError, ArithmeticError,
        sqlite3.Error,
    ) as exc:  # fmt: skip
        if _interrupted(exc):  # Ctrl-C inside an import, wrapped in another error
            print(f"sysid {args.command}: {_interrupted_line(args)}", file=sys.stderr)
            return 143 if terminated else 130
        text = " ".join(str(exc).split())  # one line, whatever the message held
        print(f"sysid {args.command}: error: {text}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"sysid {args.command}: error: out of memory; make the problem smaller",
              file=sys.stderr)  # fmt: skip
        return 2
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _interrupted_line(args: argparse.Namespace) -> str:
    """What an interrupted command says: a study's (or the main job's) how many runs its store
    holds and that the same command resumes; any other, that nothing was left half-written."""
    plain = "interrupted; no file was left half-written (each is written whole or not at all)"
    store = getattr(args, "store", None)
    if args.command not in ("study", "reproduce") or not store or not Path(store).is_file():
        return plain
    try:
        from sysid.study import ResultsStore

        with ResultsStore(store, create=False) as db:
            stored = len(db.finished())
    except (RuntimeError, OSError, sqlite3.Error, KeyboardInterrupt):  # a second Ctrl-C too
        return plain
    return (f"interrupted: {stored} runs are stored in {store}; the same command resumes where "
            "it stopped (no file was left half-written)")  # fmt: skip


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` was caused by a KeyboardInterrupt (Python wraps one raised in an import's
    class creation in a RuntimeError)."""
    seen: set[int] = set()
    cause: BaseException | None = exc
    while cause is not None and id(cause) not in seen:
        if isinstance(cause, KeyboardInterrupt):
            return True
        seen.add(id(cause))
        cause = cause.__cause__ or cause.__context__
    return False


def _stop_on_sigterm(terminated: list[int]) -> Any:
    """SIGTERM stops the command as Ctrl-C does (:class:`KeyboardInterrupt`: a study says how
    many runs are stored); returns the handler it replaced (None off the main thread)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def stop(signum: int, frame: Any) -> None:
        terminated.append(signum)
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, stop)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
