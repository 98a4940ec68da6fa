"""The figures of a study's report: what each draws, from the runs' stored arrays.

Each figure is a :class:`~sysid.report.model.FigureSpec`: a drawing function
of arrays read from the store (:mod:`sysid.report.figures`, and the one Bode
drawing of :func:`sysid.plot.bode_plot`), and a digest of those arrays (a
PNG drawn from the same data is not drawn again). What a run stored decides
what it is drawn in (:mod:`sysid.artifacts`):

* the overlays and spectra of every wave — the main set-up's featured
  estimators (:attr:`~sysid.report.model.StudyReport.featured`) against the
  measured outputs the identity run stored (the plant's reference run, for a
  plant with no identity run);
* one all-paths Bode figure per (plant, protocol) without noise — every run
  with a frequency response, against the plant reference's;
* the parameter trajectories — every run with a θ(k) history;
* the loss curves — every run with a training curve.

Colours: an estimator keeps its colour in every figure (its place in the
study), references are grey.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sysid import __version__
from sysid import artifacts as art
from sysid.report import conditions as cond
from sysid.report import figures
from sysid.report.model import FigureSpec, StudyReport
from sysid.study.plan import RunSpec
from sysid.waves.paper import wave_label

__all__ = [
    "Selection",
    "bode_figures",
    "channel_names",
    "colors",
    "data_key",
    "figures_of",
    "frequency_entries",
    "sample_interval",
]

Read = Callable[..., dict[str, np.ndarray]]


@functools.cache
def _drawing_code() -> bytes:
    """A digest of the code that draws the figures: a change to it redraws every figure."""
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    drawing = ("figures.py", "figure_plan.py", "../plot.py")
    for source in (here / name for name in drawing):
        h.update(source.read_bytes() if source.is_file() else b"")
    return h.digest()


def data_key(*parts: object) -> str:
    """A digest of the arrays and values a figure is drawn from (and the version and the code)."""
    h = hashlib.sha256(__version__.encode())
    h.update(_drawing_code())
    for part in parts:
        if isinstance(part, np.ndarray):
            h.update(str(part.dtype).encode() + str(part.shape).encode())
            h.update(np.ascontiguousarray(part).tobytes())
        elif isinstance(part, Mapping):
            for k in sorted(part):
                h.update(str(k).encode())
                h.update(data_key(part[k]).encode())
        elif isinstance(part, (tuple, list)):
            h.update(f"{type(part).__name__}{len(part)}".encode())
            h.update(data_key(*part).encode())
        else:
            h.update(repr(part).encode())
    return h.hexdigest()[:24]


def slug(text: str) -> str:
    """A file-name part from a configured name: safe characters only, else a digest."""
    safe = "".join(c if c.isalnum() or c in "-_" else "-" for c in str(text))
    if safe != str(text):
        safe = f"{safe[:24]}-{data_key('name', text)[:8]}"
    return safe


class Selection:
    """Runs of the report's main set-up: one plant, protocol, excitation, noise level, seed.

    The first run's excitation and seed, and the study's lowest noise
    (:func:`~sysid.report.conditions.quietest`: none when it has noise-free runs).
    """

    def __init__(self, runs: pd.DataFrame, plant: str, protocol: str) -> None:
        first = runs.iloc[0]
        self.runs = runs
        self.plant, self.protocol = plant, protocol
        self.snr = cond.quietest(list(runs["snr_db"]))
        self.base = {"excitation": first["excitation"], "snr_db": self.snr, "seed": first["seed"]}

    def run(self, estimator: str, plant: str | None = None) -> Any:
        """The row of ``estimator``'s run in the main set-up (None: it has none)."""
        runs = self.runs
        sel = runs[
            (runs["estimator"] == estimator)
            & (runs["plant"] == (plant or self.plant))
            & (runs["protocol"] == self.protocol)
        ]
        for k, v in self.base.items():
            same = [(pd.isna(x) and pd.isna(v)) or (not pd.isna(x) and x == v) for x in sel[k]]
            sel = sel.loc[np.array(same, dtype=bool)]
        return sel.iloc[0] if len(sel) else None

    def describe(self) -> str:
        """``realistic plant, travelling protocol, noise none, seed 0``: the set-up in words."""
        return (
            f"{self.plant} plant, {self.protocol} protocol, noise {cond.noise_label(self.snr)}, "
            f"seed {self.base['seed']}"
        )


def _data_run(runs: pd.DataFrame, selection: Selection) -> Any:
    """The row of the main set-up's run that stored the measured data (None: there is none)."""
    name = next(iter(runs[runs["keeps_data"] & (runs["plant"] == selection.plant)]["estimator"]),
                None)  # fmt: skip
    return selection.run(name) if name else None


def colors(estimators: Sequence[str], references: Sequence[str]) -> dict[str, str]:
    """Each estimator's colour (its place in the study); references grey."""
    out = {e: figures.color_of(i) for i, e in enumerate(estimators)}
    out.update({e: figures.color_of(None) for e in references})
    return out


def channel_names(read: Read, runs: pd.DataFrame) -> tuple[list[str], list[str]]:
    """(outputs, inputs) as the data run stored them (``y1, y2`` / ``u1, u2`` without one)."""
    ident = runs[runs["keeps_data"]]
    stored = read(ident.iloc[0]["config_hash"]) if len(ident) else {}
    inputs = [str(s) for s in stored.get(art.INPUT_NAMES, np.array(["u1", "u2"]))]
    outputs = [str(s) for s in stored.get(art.OUTPUT_NAMES, np.array(["y1", "y2"]))]
    return outputs, inputs


def output_units(read: Read, runs: pd.DataFrame) -> tuple[tuple[str, str], ...]:
    """``(output, unit)`` as the data run stored them (the unit empty where the data do not say)."""
    ident = runs[runs["keeps_data"]]
    stored = read(ident.iloc[0]["config_hash"]) if len(ident) else {}
    outputs, _ = channel_names(read, runs)
    units = [str(s) for s in stored.get(art.OUTPUT_UNITS, np.array([""] * len(outputs)))]
    return tuple(zip(outputs, units, strict=False))


def _spec(runs: pd.DataFrame) -> RunSpec:
    spec: RunSpec = runs["run"].iloc[0].spec
    return spec


def band(runs: pd.DataFrame, dt: float) -> tuple[float, float]:
    """The band the waves occupy: the study's high-pass to its low-pass (or Nyquist), Hz."""
    data = _spec(runs).data
    return (data.highpass_hz or 0.0, data.lowpass or 0.5 / dt)


def sample_interval(read: Read, runs: pd.DataFrame, selection: Selection | None = None) -> float:
    """The sample interval of the stored data (the data run's, else the first run's)."""
    ident = _data_run(runs, selection) if selection is not None else None
    if ident is not None:
        stored = read(ident["config_hash"])
        if art.DT in stored:
            return float(stored[art.DT])
    stored = read(runs.iloc[0]["config_hash"])
    if art.DT in stored:
        return float(stored[art.DT])
    return float(_spec(runs).data.dt)


_FRF = (art.FREQS, art.G_REAL, art.G_IMAG)


def frequency_entries(
    read: Read,
    runs: pd.DataFrame,
    estimators: list[str],
    ident: str | None,
) -> tuple[dict[str, tuple[np.ndarray, np.ndarray, str]], list[Any]]:
    """Each plant's true response, and each run's per-path error against it, with the run's
    own flags (the table combines them over the draws)."""
    truths: dict[str, tuple[np.ndarray, np.ndarray, str]] = {}
    for _, r in runs[runs["is_reference"] & ~runs["is_identity"]].iterrows():
        if r["plant"] in truths:
            continue
        response = art.read_frequency_response(read(r["config_hash"], _FRF))
        if response is not None:
            truths[r["plant"]] = (response[0], response[1], str(r["estimator"]))
    entries = []
    limits = band(runs, sample_interval(read, runs))
    for _, r in runs.iterrows():
        if r["plant"] not in truths:
            continue
        freqs, true, _ = truths[r["plant"]]
        if r["is_identity"]:
            G = np.broadcast_to(np.eye(true.shape[1], true.shape[2]), true.shape)
        elif r["is_reference"]:
            G = true  # the reference the errors are measured against: -inf on every path
        else:
            response = art.read_frequency_response(read(r["config_hash"], _FRF))
            if response is None:
                continue
            G = response[1]
        noise = cond.noise_label(r["snr_db"])
        err = cond.frequency_error(freqs, G, true, limits)
        entries.append((r["plant"], r["protocol"], noise, r["estimator"], err, str(r["flags"])))
    references = [str(e) for e in runs[runs["is_reference"]]["estimator"].unique() if e != ident]
    order = {e: i for i, e in enumerate([*estimators, ident, *references])}
    entries.sort(key=lambda x: (x[2] != "none", order.get(x[3], 99)))
    return truths, entries


def bode_figures(
    report: StudyReport,
    read: Read,
    estimators: list[str],
    palette: dict[str, str],
    truths: dict[str, tuple[np.ndarray, np.ndarray, str]],
) -> dict[str, FigureSpec]:
    """One all-paths Bode figure per (plant, protocol), at the study's lowest noise."""
    from sysid.plot import bode_plot

    runs = report.runs
    outputs, inputs = channel_names(read, runs)
    limits = band(runs, report.dt)
    level = cond.quietest(list(runs["snr_db"]))
    quiet = runs[cond.same_noise(runs["snr_db"], level)]
    words = "no noise" if level is None else f"{level:g} dB SNR"
    out = {}
    for (plant, protocol), g in quiet.groupby(["plant", "protocol"], sort=False):
        if plant not in truths:
            continue
        freqs, true, ref = truths[plant]
        models: dict[str, np.ndarray] = {}
        measured = None
        for _, r in g.iterrows():
            if r["keeps_data"]:
                measured = art.read_measured_frequency_response(read(r["config_hash"]))
            if not r["is_reference"] and r["estimator"] in estimators:
                response = art.read_frequency_response(read(r["config_hash"], _FRF))
                if response is not None:
                    models[str(r["estimator"])] = response[1]
        if not models:
            continue
        title = f"{plant} plant, {protocol} protocol, {words}: models vs the {ref}"
        out[f"bode_{slug(plant)}_{slug(protocol)}"] = FigureSpec(
            functools.partial(
                bode_plot, freqs, models, true=true, measured=measured, input_names=inputs,
                output_names=outputs, band=limits, clip=True, colors=palette,
                title=f"{title}; shaded: the band the waves occupy",
            ),
            data_key("bode-all-3", true, models, limits, title, measured),
            tuple(models),
        )  # fmt: skip
    return out


def _trajectory_entries(names: list[str], inputs: list[str], outputs: list[str]) -> list[str]:
    """Two lags of the first output and the first lag of the first input (as θ names)."""
    own = [n for n in names if n.startswith(f"-{outputs[0]}(")][:2]
    drive = [n for n in names if n.startswith(f"{inputs[0]}(")][:1]
    return [*own, *drive] or names[:3]


def _wave_figures(
    report: StudyReport, read: Read, selection: Selection, palette: dict[str, str],
    ident: dict[str, np.ndarray],
) -> dict[str, FigureSpec]:  # fmt: skip
    """An overlay and a spectrum per wave: the featured estimators against the measured outputs."""
    out: dict[str, FigureSpec] = {}
    outputs = [str(s) for s in ident.get(art.OUTPUT_NAMES, np.array(["y1", "y2"]))]
    units = [str(s) for s in ident.get(art.OUTPUT_UNITS, np.array([""] * len(outputs)))]
    stored = {
        e: read(r["config_hash"]) for e in report.featured if (r := selection.run(e)) is not None
    }
    for wave in [k.split("/", 1)[1] for k in ident if k.startswith("y/")]:
        y, t = ident[f"y/{wave}"], ident[f"t/{wave}"]
        preds = {e: a[f"sim/{wave}"] for e, a in stored.items() if f"sim/{wave}" in a}
        names = outputs[: y.shape[1]]
        label, condition = wave_label(wave), selection.describe()
        key = data_key("overlay", label, condition, t, y, preds, units)
        out[f"overlay_{wave}"] = FigureSpec(
            functools.partial(
                figures.overlay_plot,
                t,
                y,
                preds,
                label,
                names,
                colors=palette,
                units=units,
                condition=condition,
            ),
            key,
            tuple(preds),
        )
        out[f"spectrum_{wave}"] = FigureSpec(
            functools.partial(
                figures.spectrum_plot,
                report.dt,
                y,
                preds,
                label,
                names,
                colors=palette,
                condition=condition,
            ),
            data_key("spectrum", key, report.dt),
            tuple(preds),
        )
    return out


def _trajectory_figure(
    report: StudyReport, read: Read, selection: Selection, estimators: list[str],
    palette: dict[str, str], ident: dict[str, np.ndarray],
) -> dict[str, FigureSpec]:  # fmt: skip
    """The θ(k) of every estimator of the main set-up that stored a trajectory."""
    inputs = [str(s) for s in ident.get(art.INPUT_NAMES, np.array(["u1", "u2"]))]
    outputs = [str(s) for s in ident.get(art.OUTPUT_NAMES, np.array(["y1", "y2"]))]
    histories: dict[str, tuple[np.ndarray, np.ndarray, list[str]]] = {}
    for est in estimators:
        r = selection.run(est)
        if r is None:
            continue
        stored = read(r["config_hash"])
        if art.THETA_HISTORY in stored:
            names = [str(s) for s in stored[art.REGRESSOR_NAMES]]
            histories[est] = (stored[art.TIME_HISTORY], stored[art.THETA_HISTORY], names)
    if not histories:
        return {}
    entries = _trajectory_entries(next(iter(histories.values()))[2], inputs, outputs)
    protocol = report.runs[report.runs["protocol"] == selection.protocol]["run"].iloc[0].spec
    trained = (
        f"training part of {wave_label(protocol.protocol.train)}"
        if protocol.protocol.train
        else f"designed {protocol.protocol.input} input"
    )
    draw = functools.partial(
        figures.trajectory_plot, histories, entries, xlabel=f"time [s] ({trained})",
        output=outputs[0], colors=palette,
    )  # fmt: skip
    key = data_key("trajectories", {k: v[1] for k, v in histories.items()}, entries, trained)
    return {"trajectories": FigureSpec(draw, key, tuple(histories))}


def _loss_figure(report: StudyReport, read: Read) -> dict[str, FigureSpec]:
    """The training curve of every run that recorded one."""
    learned = report.runs[~report.runs["is_reference"]]
    with_curve = learned[learned["tags"].map(lambda t: t is not None and t.training_curve)]
    several = with_curve["estimator"].nunique() > 1
    curves = {}
    for _, r in with_curve.iterrows():
        stored = read(r["config_hash"])
        if art.TRAIN_LOSS in stored:
            label = f"{r['plant']} plant, {r['protocol']} protocol"
            curves[f"{r['estimator']}: {label}" if several else label] = stored[art.TRAIN_LOSS]
    if not curves:
        return {}
    draw = functools.partial(figures.loss_plot, curves)
    return {"training_loss": FigureSpec(draw, data_key("loss", curves), tuple(curves))}


def figures_of(
    report: StudyReport,
    read: Read,
    selection: Selection,
    estimators: list[str],
    palette: dict[str, str],
) -> dict[str, FigureSpec]:
    """Every figure but the Bode figures, as far as the stored arrays allow (module docstring)."""
    ident_run = _data_run(report.runs, selection)
    if ident_run is None:
        return {}
    ident = read(ident_run["config_hash"])
    out = _wave_figures(report, read, selection, palette, ident)
    out.update(_trajectory_figure(report, read, selection, estimators, palette, ident))
    out.update(_loss_figure(report, read))
    return out
