"""The paper's datasets on the dual table: closed-loop responses to the four waves.

:func:`paper_datasets` returns ``{wave: (train, test)}`` IOData pairs, where
``u`` are the two tables' reference accelerations and ``y`` their measured
accelerations (m/s²). The experiments themselves — the waves and their
processing, the excitation modes, the sampling and the measurement noise —
are the framework's and work on any plant (:mod:`sysid.experiments`, where
they are documented); this module runs them on the dual table
(:class:`~plants.dual_table.DualTable` by default, or any registered plant
by its name, :func:`sysid.registry.create_plant`) with its own options: a
damage schedule (``stiffness``) and the recorded signals.

**What the table does with the references.** They reach the controller as a
staircase held over each dt (the zero-order hold of the linear model's exact
discretisation), and the measured accelerations are recorded through an
anti-aliasing filter (:mod:`plants.recorder`). Together they delay the
measured response by about 13 ms at dt = 0.01 s, which is why the identity
baseline ŷ = u correlates at only 0.84-0.97 with y.

In ``delayed`` mode table 2's reference is table 1's shifted by the
wave-passage delay (5 samples at the defaults): all data lie on one input
subspace, a model fitted there cannot separate the two transfer paths, and
every fit says so (:class:`~sysid.exceptions.IdentifiabilityWarning`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from plants.dual_table import StiffnessSchedule
from sysid import defaults, experiments, registry
from sysid.data import IOData
from sysid.experiments import MODES, wave_references
from sysid.plant import Plant
from sysid.waves.paper import PAPER_WAVES, PaperWave

__all__ = [
    "MODES",
    "PAPER_WAVES",
    "DatasetConfig",
    "PaperWave",
    "damage_scenario",
    "identification_data",
    "make_dataset",
    "paper_datasets",
    "record_datasets",
    "wave_references",
]


@dataclass(frozen=True)
class DatasetConfig(experiments.DatasetConfig):
    """The settings of :class:`sysid.experiments.DatasetConfig`, the plant and a damage schedule.

    ``plant`` is a registered plant's name (:func:`sysid.registry.available_plants`),
    or ``""`` for a plant object (its parameters are in the datasets' metadata).

    Parameters
    ----------
    dt : float, default 0.01
        Sample interval, s.
    duration : float, default 40.0
        Record length, s.
    pad : bool, default False
        Pad a record shorter than ``duration`` with zeros after it (else it is refused).
    split : float or int, default 0.5
        The train/test split: a fraction in (0, 1), or the first test sample.
    mode : {"delayed", "same", "components"}, default "delayed"
        How the inputs are made from one wave (module docstring).
    delay : float, default 0.05
        Wave-passage delay between successive inputs in ``delayed`` mode, s.
    pga : float, optional
        Scale the references to this peak acceleration, g (default: native).
    snr_db : float, optional
        White measurement noise on y at this signal-to-noise ratio, dB (default none).
    highpass_hz : float, optional
        Corner of the zero-phase high-pass, Hz (default 0.1 Hz; None: no high-pass).
    lowpass_hz : float or "auto", optional
        Corner of the zero-phase low-pass, Hz; ``"auto"`` (default): 15 Hz or 0.4/dt
        when that is lower; None: no low-pass.
    seed : int, default 0
        Seeds the artificial wave and the measurement noise.
    artificial : ArtificialSettings, optional
        The artificial wave's settings (fixed by the studies).
    plant : str, default "linear"
        A registered plant's name, or ``""`` for a plant object.
    stiffness : tuple of (float, float), optional
        Damage schedule ``((t, factor), ...)``: the specimen link stiffness becomes
        ``factor`` times its value at t (s).
    """

    plant: str = "linear"
    stiffness: tuple[tuple[float, float], ...] | None = None

    def validate(self) -> None:
        """Check every setting; raise ``ValueError`` naming the bad one.

        Raises
        ------
        ValueError
            A setting out of range, or a plant name that is not registered.
        """
        super().validate()
        kinds = registry.available_plants()
        if self.plant and self.plant not in kinds:
            raise ValueError(
                f"plant must be one of {kinds} (or a plant object); got {self.plant!r}"
            )


def _make_plant(plant: Any) -> Plant:
    """A plant object as it is, or the registered plant of that name."""
    if isinstance(plant, Plant):
        return plant
    if not isinstance(plant, str) or plant not in registry.available_plants():
        raise ValueError(
            f"plant must be one of {registry.available_plants()} or a plant object; got {plant!r}"
        )
    return registry.create_plant(plant)


def _stiffness_options(stiffness: StiffnessSchedule | None) -> dict[str, Any]:
    return {} if stiffness is None else {"stiffness": stiffness}


def make_dataset(wave: str, config: DatasetConfig | None = None, *, plant: Any = None) -> IOData:
    """The whole record of one wave (before the train/test split), with its full metadata.

    Parameters
    ----------
    wave : str
        A paper wave's or a shipped record's name (:data:`PAPER_WAVES`).
    config : DatasetConfig, optional
        The settings (default: ``DatasetConfig()``).
    plant : str or Plant, optional
        The plant, overriding ``config.plant``: a registered name or a plant object.

    Returns
    -------
    IOData
        The references ``u`` and the plant's recorded outputs ``y`` (m/s²).
    """
    cfg = config or DatasetConfig()
    sim = _make_plant(cfg.plant if plant is None else plant)
    return experiments.simulate_wave(sim, wave, cfg, **_stiffness_options(cfg.stiffness))


def paper_datasets(
    *,
    dt: float = defaults.DT,
    duration: float = defaults.DURATION_S,
    split: float | int = defaults.SPLIT,
    mode: str = "delayed",
    delay: float = defaults.DELAY_S,
    pga: float | None = None,
    snr_db: float | None = None,
    plant: str | Plant = "linear",
    stiffness: StiffnessSchedule | None = None,
    highpass_hz: float | None = defaults.HIGHPASS_HZ,
    lowpass_hz: float | str | None = defaults.LOWPASS_HZ,
    seed: int = 0,
    include: Sequence[Any] | None = None,
    cache_dir: str | Path | None = None,
) -> dict[str, tuple[IOData, IOData]]:
    """``{wave: (train, test)}`` for the four paper waves (or any waves) on the dual table.

    Parameters
    ----------
    dt, duration, split :
        Sample interval (s), record length (s), and the train/test split
        (fraction, or first test sample). Defaults: 0.01 s, 40 s, 0.5.
    mode : {"delayed", "same", "components"}
    delay : float
        Wave-passage delay of table 2 in ``delayed`` mode, s.
    pga : float, optional
        Scale the references to this peak acceleration, g (default: native).
    snr_db : float, optional
        Add white measurement noise to y at this signal-to-noise ratio, dB.
    plant : str or Plant
        A registered plant's name (``"linear"``, ``"nonlinear"``, ``"realistic"``, ...) or a plant.
    stiffness : damage schedule, optional
        ``[(t, factor), ...]``: the specimen link stiffness changes at t (s).
    highpass_hz, lowpass_hz : float or None
        Zero-phase band limits of the references (table stroke; operating band), Hz.
    seed : int
        Seeds the artificial wave and the measurement noise.
    include : sequence, optional
        The waves (default: the four :data:`PAPER_WAVES`): paper waves, shipped
        records, record files, GroundMotions (:func:`sysid.waves.resolve`).
        :func:`record_datasets` is the shorthand for one record.
    cache_dir : path, optional
        Store each dataset as ``.npz`` with its metadata, and read it from
        there when the same settings are asked for again.

    Returns
    -------
    dict of str to (IOData, IOData)
        ``{wave: (train, test)}``, references ``u`` and measured accelerations ``y``
        (m/s²) of both tables.

    Raises
    ------
    ValueError
        A setting out of range (:meth:`DatasetConfig.validate`), or an unknown plant.
    """
    stiff = tuple((float(t), float(f)) for t, f in stiffness) if stiffness is not None else None
    plant_name = (
        plant if isinstance(plant, str) else ""
    )  # a plant object: described in the metadata
    cfg = DatasetConfig(
        dt=dt,
        duration=duration,
        split=split,
        mode=mode,
        delay=delay,
        pga=pga,
        snr_db=snr_db,
        plant=plant_name,
        stiffness=stiff,
        highpass_hz=highpass_hz,
        lowpass_hz=lowpass_hz,
        seed=seed,
    )
    cfg.validate()
    return experiments.wave_datasets(
        _make_plant(plant), cfg, include=include, cache_dir=cache_dir, **_stiffness_options(stiff)
    )


def identification_data(
    kind: str = "noise",
    *,
    dt: float = defaults.DT,
    duration: float = defaults.DURATION_S,
    amplitude: float = 0.3,
    band: tuple[float, float] = (0.2, 15.0),
    plant: str | Plant = "linear",
    snr_db: float | None = None,
    stiffness: StiffnessSchedule | None = None,
    outputs: Sequence[str] | None = None,
    levels: tuple[float, float] | None = None,
    level_seconds: float = 2.0,
    seed: int = 0,
) -> IOData:
    """A designed identification experiment on the dual table (seed Section 3.1, step 1).

    :func:`sysid.experiments.identification_experiment` on ``plant``, with
    the dual table's options: a damage schedule (``stiffness``,
    ``[(t, factor), ...]``: the specimen link stiffness changes at t, s) and
    the measured signals (``outputs``, :data:`plants.dual_table.SIGNALS`;
    default the two table accelerations). The other parameters are those of
    :func:`~sysid.experiments.identification_experiment`.

    Parameters
    ----------
    kind : {"noise", "multisine", "prbs"}, default "noise"
        Band-limited Gaussian noise, a Schroeder multisine, or a PRBS, independent on
        every input.
    dt : float, default 0.01
        Sample interval, s.
    duration : float, default 40.0
        Length, s.
    amplitude : float, default 0.3
        Peak reference acceleration, g.
    band : tuple of (float, float), default (0.2, 15.0)
        Pass band, Hz (a PRBS uses ``(0, band[1])``).
    plant : str or Plant, default "linear"
        A registered plant's name or a plant object.
    snr_db : float, optional
        White measurement noise on y at this signal-to-noise ratio, dB.
    stiffness : sequence of (float, float), optional
        Damage schedule ``[(t, factor), ...]``: the specimen link stiffness changes at
        t, s.
    outputs : sequence of str, optional
        The recorded signals (the plant's ``signals``); default the plant's
        ``output_names`` (the two table accelerations; with a frame specimen,
        its storeys' accelerations too).
    levels : tuple of (float, float), optional
        Cover a range of amplitudes: levels held ``level_seconds`` each, drawn
        log-uniformly between these fractions of ``amplitude``.
    level_seconds : float, default 2.0
        How long each level is held, s.
    seed : int, default 0
        Seeds the input and the measurement noise.

    Returns
    -------
    IOData
        The references ``u`` and the recorded ``outputs`` ``y``, with the experiment's
        metadata.
    """
    return experiments.identification_experiment(
        _make_plant(plant), kind, dt=dt, duration=duration, amplitude=amplitude, band=band,
        snr_db=snr_db, levels=levels, level_seconds=level_seconds, seed=seed,
        stiffness=stiffness, **({} if outputs is None else {"outputs": outputs}),
    )  # fmt: skip


def damage_scenario(
    drop: float = 0.3,
    at: float = 0.5,
    *,
    duration: float = 80.0,
    dt: float = defaults.DT,
    amplitude: float = 0.3,
    outputs: Sequence[str] = ("as",),
    snr_db: float | None = 50.0,
    seed: int = 0,
) -> IOData:
    """A test in which the specimen cracks: its link stiffness drops by ``drop`` at ``at``.

    Band-limited noise (0.2-15 Hz, peak ``amplitude`` g) drives both tables;
    at ``at · duration`` seconds the stiffness of both links falls to
    ``(1 - drop)`` of its value, so the specimen's mode moves from f₀ to
    f₀·sqrt(1 - drop) (4.0 Hz to 3.35 Hz by default). The default output is
    the specimen's acceleration (``as``), where the change shows most; the
    table accelerations see it only through the weak coupling. For the
    tracking estimators (RLS, Kalman) of the toolkit.

    Parameters
    ----------
    drop : float, default 0.3
        Fraction of the link stiffness lost, in (0, 1).
    at : float, default 0.5
        When it is lost, as a fraction of ``duration`` in (0, 1).
    duration : float, default 80.0
        Length of the test, s.
    dt : float, default 0.01
        Sample interval, s.
    amplitude : float, default 0.3
        Peak reference acceleration, g.
    outputs : sequence of str, default ("as",)
        The recorded signals (:data:`plants.dual_table.SIGNALS`).
    snr_db : float or None, default 50.0
        Measurement noise on y, dB; None for none.
    seed : int, default 0
        Seeds the input and the measurement noise.

    Returns
    -------
    IOData
        The test; its metadata record ``drop`` and ``drop_time_s`` (s).

    Raises
    ------
    ValueError
        ``drop`` or ``at`` outside (0, 1).
    """
    if not 0.0 < drop < 1.0:
        raise ValueError(f"drop must be a fraction in (0, 1); got {drop!r}")
    if not 0.0 < at < 1.0:
        raise ValueError(f"at must be a fraction of the duration in (0, 1); got {at!r}")
    data = identification_data(
        "noise", dt=dt, duration=duration, amplitude=amplitude, band=(0.2, 15.0), snr_db=snr_db,
        stiffness=[(at * duration, 1.0 - drop)], outputs=outputs, seed=seed,
    )  # fmt: skip
    meta = data.meta
    meta.update({"wave": "damage-scenario", "drop": drop, "drop_time_s": at * duration})
    return data.replace(meta=meta)


def record_datasets(
    record: Any,
    *,
    second: Any = None,
    name: str | None = None,
    units: str | None = None,
    record_dt: float | None = None,
    **settings: Any,
) -> tuple[IOData, IOData]:
    """(train, test) of one record on the dual table — the code the paper datasets use.

    Parameters
    ----------
    record : path, GroundMotion, array, or a wave/record name
        Anything :func:`sysid.waves.resolve` takes: a PEER AT2 file, a CSV or
        text table, a :class:`~sysid.waves.GroundMotion`, an array of
        accelerations (with ``record_dt``).
    second : path, GroundMotion or array, optional
        The second horizontal component (for ``mode="components"``).
    name : str, optional
        The wave's name in the datasets' metadata (default: the file stem).
    units : str, optional
        Units of a text file that does not state them, or of an array (default m/s²).
    record_dt : float, optional
        The record's sample interval where the file has none, or of an array.
    **settings :
        As for :func:`paper_datasets` (``mode``, ``plant``, ``snr_db``, ``pga``,
        ``dt``, ``duration``, ``split``, ``seed``, ``cache_dir``, ...).

    Returns
    -------
    train : IOData
        The record's first part on the plant.
    test : IOData
        The rest.

    Raises
    ------
    TypeError
        ``include`` among the settings (one record only).

    Examples
    --------
    >>> train, test = record_datasets("RSN1063_NORTHR_RRS228.AT2", mode="same",
    ...                               plant="nonlinear", snr_db=30)  # doctest: +SKIP
    """
    from sysid import waves

    if "include" in settings:
        raise TypeError("record_datasets() takes one record; use paper_datasets(include=[...])")
    source = waves.resolve(record, second=second, name=name, units=units, dt=record_dt)
    return paper_datasets(include=[source], **settings)[source.name]
