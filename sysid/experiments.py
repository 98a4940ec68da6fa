"""Experiments on any plant: wave datasets and designed identification inputs.

:func:`wave_datasets` drives a plant (anything following :mod:`sysid.plant`)
with reference inputs made from earthquake waves and returns ``{wave: (train,
test)}``; :func:`identification_experiment` drives it with a designed input.
Every estimator in a study is judged on exactly these. ``u`` are the plant's
inputs (for a shaking table: the reference accelerations) and ``y`` what the
plant records.

**Sampling** (:mod:`sysid.defaults`): dt = 0.01 s, 40 s per record, split at
the half (2000 + 2000 samples) by default; all three are settings, recorded
in every dataset's metadata.

**Processing of each record**, in order: baseline correction (velocity
polynomial, order 2); resampling to dt with an anti-aliasing filter; a window
of ``duration`` starting 1 s before 1 % of the Arias intensity, or earlier
where the record would end inside that window (no window runs past a
record's end; a ``duration`` longer than the whole record is refused unless
``pad=True`` asks for zeros after it, and the datasets' metadata say how many
seconds: ``padded_s``); zero-phase
4th-order Butterworth filters that band-limit the drive signal, a high-pass
at ``highpass_hz`` (0.1 Hz by default) and a low-pass at ``lowpass_hz``
(``"auto"``: 15 Hz or 0.4/dt when that is lower); 1 s cosine tapers at both
ends, so the plant starts and ends at rest; optional scaling to ``pga`` (g).

**Input relations** (``mode``): how the inputs of a plant with n inputs are
made from one wave. ``delayed`` (default): input k (k = 0, ..., n - 1) gets
the wave delayed by k · ``delay`` (a travelling wave that reaches each input
``delay`` seconds after the one before; the default of 0.05 s is an
assumption of this toolkit, not a measured relation); ``same``: every input
gets the same signal; ``components``: input k gets the wave's k-th horizontal
component (a record has two; the artificial wave makes one per input, with
seed + k). With ``delayed`` or ``same`` inputs every input is a copy of the
first: a model fitted on such data learns only the sum of the paths the
relation combines, never the paths apart, and holds only for inputs with that
relation; every ``fit`` says so (:class:`~sysid.exceptions.IdentifiabilityWarning`).
Use ``components`` or a designed input to identify the paths.

**The artificial wave** has its strong phase from 4 to 30 s (envelope
``rise=0.1``, ``strong=0.75`` of 40 s), so that, as for the records, both
the training and the test half hold real motion.

**Measurement noise** (``snr_db``): white Gaussian noise on y at that SNR per
output channel (:mod:`sysid.noise`, which also states the seeding).
:func:`wave_datasets` sets it on the training part and on the test part
separately (each from its own rms); :func:`simulate_wave` (a whole record)
and :func:`identification_experiment` on the whole record.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from sysid import __version__, defaults, noise, waves
from sysid.data import IOData, to_json
from sysid.exceptions import DataFormatError
from sysid.plant import Plant
from sysid.waves.paper import PAPER_WAVES
from sysid.waves.units import pga_limit

__all__ = [
    "INPUTS",
    "MODES",
    "ArtificialSettings",
    "DatasetConfig",
    "identification_experiment",
    "simulate_wave",
    "taper",
    "wave_datasets",
    "wave_references",
]

#: Excitation modes of the wave datasets (module docstring).
MODES = defaults.MODES
#: Kinds of designed identification input.
INPUTS = defaults.INPUTS


@dataclass(frozen=True)
class ArtificialSettings:
    """The GB 50011-2010 artificial wave of the datasets (:func:`sysid.waves.artificial_wave`)."""

    intensity: int = 8
    level: str = "frequent"
    site_class: str = "II"
    group: int = 1
    rise: float = 0.1
    strong: float = 0.75


#: Metadata of the settings a study sets per run, not in its ``[data]`` table.
_PER_RUN = {"toml": False}


@dataclass(frozen=True)
class DatasetConfig:
    """Every setting that determines a wave dataset (module docstring for their meaning).

    A study's ``[data]`` table sets the others; ``mode``, ``snr_db`` and
    ``seed`` are each run's own, and ``artificial`` is fixed.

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
    """

    dt: float = defaults.DT
    duration: float = defaults.DURATION_S
    pad: bool = False
    split: float | int = defaults.SPLIT
    mode: str = field(default="delayed", metadata=_PER_RUN)
    delay: float = defaults.DELAY_S
    pga: float | None = None
    snr_db: float | None = field(default=None, metadata=_PER_RUN)
    highpass_hz: float | None = defaults.HIGHPASS_HZ
    lowpass_hz: float | str | None = defaults.LOWPASS_HZ
    seed: int = field(default=0, metadata=_PER_RUN)
    artificial: ArtificialSettings = field(default_factory=ArtificialSettings, metadata=_PER_RUN)

    @property
    def lowpass(self) -> float | None:
        """The low-pass corner in Hz (resolving ``"auto"``)."""
        if self.lowpass_hz == "auto":
            return min(defaults.LOWPASS_MAX_HZ, 0.4 / self.dt)
        if isinstance(self.lowpass_hz, str):
            return None  # rejected by validate()
        return self.lowpass_hz

    def validate(self) -> None:
        """Check every setting; raise ``ValueError`` naming the bad one."""
        if isinstance(self.lowpass_hz, str) and self.lowpass_hz != "auto":
            raise ValueError(
                f"lowpass_hz must be 'auto', None or a frequency in Hz; got {self.lowpass_hz!r}"
            )

        def positive(name: str) -> None:
            v = getattr(self, name)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not math.isfinite(v)
                or v <= 0
            ):
                raise ValueError(f"{name} must be a positive number; got {v!r}")

        positive("dt")
        positive("duration")
        n = round(self.duration / self.dt)
        if n < defaults.MIN_SAMPLES:
            raise ValueError(
                f"duration = {self.duration:g} s at dt = {self.dt:g} s is {n} sample"
                f"{'' if n == 1 else 's'}; the "
                f"references' band filters and the spectral estimates need at least "
                f"{defaults.MIN_SAMPLES} ({defaults.MIN_SAMPLES * self.dt:g} s at this dt)"
            )
        if not isinstance(self.pad, bool):
            raise ValueError(f"pad must be True or False; got {self.pad!r}")
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {list(MODES)}; got {self.mode!r}")
        if not (isinstance(self.split, float) and 0 < self.split < 1) and not (
            isinstance(self.split, int) and not isinstance(self.split, bool) and self.split > 0
        ):
            raise ValueError(
                f"split must be a fraction in (0, 1) or a sample index; got {self.split!r}"
            )
        if isinstance(self.split, int) and self.split >= n:
            raise ValueError(
                f"split = {self.split} leaves no test part: the waves have {n} samples "
                f"({self.duration:g} s at dt = {self.dt:g} s)"
            )
        if not (isinstance(self.delay, (int, float)) and self.delay >= 0):
            raise ValueError(f"delay must be >= 0 s; got {self.delay!r}")
        if self.delay >= self.duration:
            raise ValueError(
                f"delay = {self.delay:g} s must be shorter than the duration of "
                f"{self.duration:g} s (a delayed copy that long holds no motion)"
            )
        if self.pga is not None and not (
            isinstance(self.pga, (int, float)) and not isinstance(self.pga, bool) and self.pga > 0
        ):
            raise ValueError(
                f"pga must be None (native) or a positive value in g; got {self.pga!r}"
            )
        if self.pga is not None and (refused := pga_limit(self.pga)) is not None:
            raise ValueError(
                f"pga = {self.pga:g} g is {refused}; is it in g (--pga takes g, not m/s^2)?"
            )
        noise.check_snr(self.snr_db, "snr_db")
        self._check_band_fits_dt()
        for name in ("highpass_hz", "lowpass_hz"):
            v = self.lowpass if name == "lowpass_hz" else self.highpass_hz
            if v is not None and not (isinstance(v, (int, float)) and 0 < v < 0.5 / self.dt):
                raise ValueError(
                    f"{name} must be None or in (0, Nyquist = {0.5 / self.dt:g} Hz); got {v!r}"
                )
        high, low = self.highpass_hz, self.lowpass
        if high is not None and low is not None and high >= low:
            raise ValueError(
                f"highpass_hz = {high:g} Hz must be below lowpass_hz = {low:g} Hz: the band "
                "between them is what the waves keep"
            )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"seed must be an integer; got {self.seed!r}")
        check_length(self.duration, self.dt)

    def _check_band_fits_dt(self) -> None:
        """Refuse a dt too coarse for the table's band (the default high-pass corner above
        Nyquist, or above the default low-pass corner 0.4/dt) in words of dt and the band, not
        of parameters a user who never set them does not know."""
        high, nyquist = self.highpass_hz, 0.5 / self.dt
        if high != defaults.HIGHPASS_HZ or not isinstance(high, (int, float)):
            return
        auto = self.lowpass_hz == defaults.LOWPASS_HZ
        low = self.lowpass
        if high >= nyquist:
            why = f"its Nyquist frequency 0.5/dt = {nyquist:g} Hz"
        elif auto and low is not None and high >= low:
            why = f"its low-pass corner 0.4/dt = {low:g} Hz (Nyquist {nyquist:g} Hz)"
        else:
            return
        band = f"high-pass at {high:g} Hz" + (
            f", low-pass at min({defaults.LOWPASS_MAX_HZ:g} Hz, 0.4/dt)" if auto else ""
        )
        coarsest = (0.4 if auto else 0.5) / high
        raise ValueError(
            f"dt = {self.dt:g} s is too coarse for the table's band ({band}): {why} is not above "
            f"the high-pass corner of {high:g} Hz; use dt < {coarsest:g} s, or keep the record's "
            "band (highpass_hz and lowpass_hz None; --no-band-limit in sysid simulate)"
        )

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain data (recorded in every dataset's metadata).

        Returns
        -------
        dict
            Every field by name (``artificial`` as a dict of its own).
        """
        return asdict(self)


#: Bytes a simulated sample costs at most (states, filters, outputs and copies of the plant).
BYTES_PER_SAMPLE = 8 * 256


def check_length(duration: float, dt: float) -> None:
    """Refuse, before allocating, a record too long for this machine's memory."""
    from sysid._memory import SHARE, available_bytes, human_bytes

    n = duration / dt
    need = n * BYTES_PER_SAMPLE
    free = available_bytes()
    if need > SHARE * free:
        raise ValueError(
            f"duration = {duration:g} s at dt = {dt:g} s is {n:.3g} samples; simulating it needs "
            f"about {human_bytes(need)} and this machine has {human_bytes(free)} available"
        )


def taper(n: int, dt: float, seconds: float = 1.0) -> np.ndarray:
    """Cosine tapers of ``seconds`` at both ends of ``n`` samples (at most a quarter each)."""
    m = min(n // 4, max(1, round(seconds / dt)))
    w = np.ones(n)
    ramp = 0.5 * (1 - np.cos(np.pi * np.arange(m) / m))
    w[:m] = ramp
    w[n - m :] = ramp[::-1]
    return w


def _process(gm: waves.GroundMotion, cfg: DatasetConfig, start: float) -> np.ndarray:
    g = gm.baseline_correct(2).resample(cfg.dt).window(start, cfg.duration)
    import scipy.signal  # here: slow to import, and only simulating needs it

    acc = np.array(g.acc)
    for kind, f in (("highpass", cfg.highpass_hz), ("lowpass", cfg.lowpass)):
        if f is not None:
            sos = scipy.signal.butter(4, f, kind, fs=1.0 / cfg.dt, output="sos")
            acc = scipy.signal.sosfiltfilt(sos, acc)
    return acc * taper(acc.size, cfg.dt)


def _delayed(x: np.ndarray, delay: float, dt: float) -> np.ndarray:
    t = np.arange(x.size) * dt
    return np.interp(t - delay, t, x, left=0.0)


def wave_references(
    wave: Any, config: DatasetConfig | None = None, n_inputs: int = 2
) -> tuple[np.ndarray, dict[str, Any]]:
    """The reference inputs (N, ``n_inputs``) made from a wave, and metadata.

    ``wave`` is anything :func:`sysid.waves.resolve` takes: a paper wave, a
    shipped record, a record file, a :class:`~sysid.waves.GroundMotion` (or a
    pair), or a :class:`~sysid.waves.WaveSource`. The inputs follow the
    config's input relation (module docstring); ``components`` mode needs a
    wave with a component per input (records have two). A pair of records given
    for another mode, which would make every input from the first and ignore the
    second, is refused.
    """
    cfg = config or DatasetConfig()
    cfg.validate()
    if isinstance(n_inputs, bool) or not isinstance(n_inputs, int) or n_inputs < 1:
        raise ValueError(f"n_inputs must be an integer >= 1; got {n_inputs!r}")
    _check_pair(wave, cfg, "wave_references")
    source = waves.resolve(wave)
    parts = n_inputs if cfg.mode == "components" else 1
    motions, start, provenance = _components(source, cfg, parts)
    if not source.artificial:
        _check_records(source.name, motions[:parts], cfg)
    first = _process(motions[0], cfg, start)
    if cfg.mode == "same":
        columns = [first] + [first.copy() for _ in range(n_inputs - 1)]
    elif cfg.mode == "delayed":
        columns = [first] + [_delayed(first, k * cfg.delay, cfg.dt) for k in range(1, n_inputs)]
    else:
        columns = [first] + [_process(m, cfg, start) for m in motions[1:]]
    u = np.column_stack(columns)
    resampled = [m.resample(cfg.dt) for m in motions[:parts]]
    # the records the references are made from, before the band limits and any pga=
    peaks = [
        float(np.max(np.abs(r.window(start, cfg.duration).acc), initial=0.0)) for r in resampled
    ]
    if cfg.pga is not None:
        peak = float(np.max(np.abs(u)))
        if peak == 0.0 or peak < 1e-9 * max(peaks):  # nothing left of the record to scale
            raise ValueError(
                f"wave {source.name!r}: its references are zero over the {cfg.duration:g} s "
                f"window from {start:g} s in the table's band ({_band(cfg)}): there is no "
                f"motion to scale to pga = {cfg.pga:g} g"
            )
        u *= cfg.pga * waves.G / peak
    n = round(cfg.duration / cfg.dt)
    i0 = round(start / cfg.dt)
    padded = max((n - (r.npts - i0) for r in resampled), default=0)
    meta = {
        "wave": source.name, "label": source.label, "stands_in_for": source.stands_in_for,
        "records": [m.name for m in motions], "window_start_s": start, "mode": cfg.mode,
        "reference_pga_g": float(np.max(np.abs(u)) / waves.G), "provenance": provenance,
        "record_pga_g": max(peaks) / waves.G, "padded_s": max(0, padded) * cfg.dt,
    }  # fmt: skip
    return u, meta


def _is_pair(wave: Any) -> bool:
    """A pair of records (two GroundMotions or files), as :func:`sysid.waves.resolve` reads it."""
    return (
        isinstance(wave, (tuple, list))
        and len(wave) == 2
        and all(isinstance(w, (waves.GroundMotion, str, Path)) for w in wave)
    )


def _check_pair(wave: Any, cfg: DatasetConfig, where: str) -> None:
    """Refuse a pair of records given for a mode that would use only the first: only the
    ``components`` mode gives each input its own component. (A wave that carries two components
    of its own, a paper wave or a WaveSource, serves every mode.)"""
    if _is_pair(wave) and cfg.mode != "components":
        raise ValueError(
            f"{where}: a pair of records is used only in mode 'components' (a component per "
            f"input); mode {cfg.mode!r} makes every input from the first record and would ignore "
            "the second: pass one record, or mode='components'"
        )


def _band(cfg: DatasetConfig) -> str:
    """The references' band, as words: ``0.1-15 Hz``."""
    return f"{cfg.highpass_hz or 0:g}-{cfg.lowpass or 0.5 / cfg.dt:g} Hz"


def _check_records(wave: str, motions: Sequence[waves.GroundMotion], cfg: DatasetConfig) -> None:
    """Refuse records the references cannot honestly be made from: one shorter than the
    duration asked (unless ``cfg.pad``), one of a PGA no table can produce, and an all-zero
    one that ``pga=`` would scale (a division by zero)."""
    for m in motions:
        if cfg.duration > m.duration + 0.5 * cfg.dt and not cfg.pad:
            raise ValueError(
                f"wave {wave!r}: record {m.name!r} is {m.duration:g} s long; duration = "
                f"{cfg.duration:g} s is longer, and the rest would be zeros: ask for at most "
                f"{m.duration:g} s, or pad=True (--pad on the command line) to zero-pad the "
                "record's end"
            )
        refused = pga_limit(m.pga_g)
        if refused is not None:
            raise ValueError(
                f"wave {wave!r}: record {m.name!r} has a PGA of {m.pga_g:.3g} g, {refused}: "
                "are its units right?"
            )
        if cfg.pga is not None and m.pga == 0.0:
            raise ValueError(
                f"wave {wave!r}: record {m.name!r} is all zeros: there is no motion to scale "
                f"to pga = {cfg.pga:g} g"
            )


def _components(
    source: waves.WaveSource, cfg: DatasetConfig, count: int
) -> tuple[list[waves.GroundMotion], float, dict[str, Any]]:
    """``count`` horizontal components of a wave, the window start (s) and their provenance."""
    if source.artificial:
        art = asdict(cfg.artificial)
        motions = [
            waves.artificial_wave(cfg.duration, cfg.dt, seed=cfg.seed + k, **art)
            for k in range(count)
        ]
        return motions, 0.0, {"artificial": motions[0].meta}
    assert source.first is not None
    motions = [source.first] + ([source.second] if source.second is not None else [])
    if count > len(motions):
        raise ValueError(
            f"wave {source.name!r} has {len(motions)} component(s); 'components' mode for "
            f"{count} inputs needs {count} (resolve(..., second=FILE) or a pair of records)"
        )
    motions = motions[:count]
    # the window starts before the strong motion, earlier where the record ends first: it never
    # runs past the record's end (only a record shorter than the window is padded, when asked)
    room = min(g.duration for g in motions) - cfg.duration
    start = round(max(0.0, min(source.first.strong_motion_start(), room)), 9)
    return motions, start, {g.name: g.meta for g in motions}


def _check_plant(plant: object, where: str) -> Plant:
    if not isinstance(plant, Plant):
        raise TypeError(
            f"{where}: plant must follow the plant protocol (a sysid.plant.Plant); "
            f"got {type(plant).__name__}"
        )
    if not plant.input_names:
        raise ValueError(
            f"{where}: the plant names no inputs (Plant.input_names): the wave experiments make "
            "one reference signal per input"
        )
    return plant


def simulate_wave(
    plant: Plant,
    wave: Any,
    config: DatasetConfig | None = None,
    *,
    meta: dict[str, Any] | None = None,
    **simulate_options: Any,
) -> IOData:
    """The whole record of one wave through ``plant`` (before the split), with its metadata.

    ``wave`` is anything :func:`sysid.waves.resolve` takes (a paper wave, a
    shipped record, a record file, a GroundMotion). ``simulate_options`` go
    to ``plant.simulate`` (a damage schedule, the recorded signals, ...);
    ``meta`` adds to the dataset's metadata.
    """
    cfg = config or DatasetConfig()
    _check_plant(plant, "simulate_wave")
    cfg.validate()
    _check_pair(wave, cfg, "simulate_wave")
    source = waves.resolve(wave)
    u, wave_meta = wave_references(source, cfg, len(plant.input_names))
    data = plant.simulate(u, cfg.dt, **simulate_options)
    data = noise.noisy(data, cfg.snr_db, cfg.seed, noise.wave_stream(source.name))
    info = {**plant.describe(), **data.meta}
    info.update(wave_meta)
    info.update({"config": cfg.to_dict(), "snr_db": cfg.snr_db, "package_version": __version__})
    info.update(meta or {})
    return data.replace(meta=info)


def _cache_path(cache_dir: Path, wave: str, key: dict[str, Any]) -> Path:
    text = to_json({"wave": wave, **key, "version": __version__})
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    return cache_dir / f"{wave}-{digest}.npz"


def wave_datasets(
    plant: Plant,
    config: DatasetConfig | None = None,
    *,
    include: Sequence[Any] | None = None,
    cache_dir: str | Path | None = None,
    meta: dict[str, Any] | None = None,
    **simulate_options: Any,
) -> dict[str, tuple[IOData, IOData]]:
    """``{wave: (train, test)}`` of waves through ``plant`` (module docstring).

    Parameters
    ----------
    plant : Plant
        Any plant (one reference signal per input, by the input relation ``mode``).
    config : DatasetConfig, optional
        Sampling, excitation mode, scaling, noise and seed.
    include : sequence, optional
        The waves (default: the four :data:`~sysid.waves.PAPER_WAVES`): paper
        wave or shipped record names, record files, GroundMotions or
        :class:`~sysid.waves.WaveSource` objects (:func:`sysid.waves.resolve`);
        the keys of the result are their names.
    cache_dir : path, optional
        Store each dataset as ``.npz`` with its metadata, and read it from
        there when the same plant, settings and record samples are asked for again
        (an unreadable cache file warns and is made again).
    meta : dict, optional
        Extra metadata for every dataset.
    **simulate_options :
        Passed to ``plant.simulate``.
    """
    cfg = config or DatasetConfig()
    cfg.validate()
    _check_plant(plant, "wave_datasets")
    snr, cfg = cfg.snr_db, replace(cfg, snr_db=None)  # noise goes on each part (docstring)
    for w in include or ():
        _check_pair(w, cfg, "wave_datasets")
    sources = [waves.resolve(w) for w in (list(PAPER_WAVES) if include is None else include)]
    names = [s.name for s in sources]
    if len(set(names)) != len(names):
        raise ValueError(f"wave_datasets: two waves share a name: {names}")
    out: dict[str, tuple[IOData, IOData]] = {}
    for source in sources:
        path = None
        if cache_dir is not None:
            key = {
                "config": cfg.to_dict(),
                "plant": plant.describe(),
                "options": simulate_options,
                "meta": meta or {},
                **source.key(),
            }
            path = _cache_path(Path(cache_dir), source.name, key)
        data = None
        if path is not None and path.exists():
            try:
                data = IOData.load(path)
            except (DataFormatError, ValueError, OSError) as exc:
                import warnings

                warnings.warn(
                    f"cached dataset {path} is unreadable ({exc}); it is made again",
                    RuntimeWarning,
                    stacklevel=2,
                )
        if data is None:
            data = simulate_wave(plant, source, cfg, meta=meta, **simulate_options)
            if path is not None:
                data.save(path)
        out[source.name] = noise.noisy_split(data.split(cfg.split), snr, cfg.seed, source.name)
    return out


def identification_experiment(
    plant: Plant,
    kind: str = "noise",
    *,
    dt: float = defaults.DT,
    duration: float = defaults.DURATION_S,
    amplitude: float = 0.3,
    band: tuple[float, float] = (0.2, 15.0),
    snr_db: float | None = None,
    levels: tuple[float, float] | None = None,
    level_seconds: float = 2.0,
    seed: int = 0,
    **simulate_options: Any,
) -> IOData:
    """A designed identification experiment on ``plant`` (seed Section 3.1, step 1).

    Parameters
    ----------
    plant : Plant
    kind : {"noise", "multisine", "prbs"}
        Band-limited Gaussian noise, a Schroeder multisine, or a PRBS
        (:mod:`sysid.waves.idinput`), independent on every input.
    dt, duration : float
        Sample interval and length, s.
    amplitude : float
        Peak reference acceleration, g (default 0.3 g, the waves' range); for a
        plant whose inputs are not accelerations (its ``input_unit`` is not
        m/s², e.g. the open loop's valve commands in V), the peak in that unit.
    band : (float, float)
        Pass band, Hz (a PRBS uses ``(0, band[1])``).
    snr_db : float, optional
        Measurement noise on y (module docstring).
    levels : (float, float), optional
        Cover a range of amplitudes, not only the peak: the signal is
        modulated by a smooth envelope that holds a level for ``level_seconds``,
        the levels drawn log-uniformly between these fractions of
        ``amplitude`` (independently per input). Earthquake records spend most
        of their time far below their peak — the codas of the test halves are
        at a few percent — and a model trained at one amplitude only may not
        know what the system does at small ones.
    seed : int
    **simulate_options :
        Passed to ``plant.simulate`` (for the dual table: ``stiffness``,
        ``outputs``).
    """
    if not isinstance(plant, Plant):
        raise TypeError(
            "identification_experiment: plant must follow the plant protocol (a "
            f"sysid.plant.Plant); got {type(plant).__name__}"
        )
    check_length(duration, dt)
    n = round(duration / dt)
    unit = getattr(plant, "input_unit", "m/s^2")
    a = amplitude * waves.G if unit == "m/s^2" else amplitude
    channels = len(plant.input_names)
    u = _designed_input(kind, n, dt, band, a, channels, seed)
    if levels is not None:
        u = u * _level_envelope(levels, level_seconds, n, dt, channels, seed)
    u = u * taper(n, dt)[:, None]
    data = noise.noisy(plant.simulate(u, dt, **simulate_options), snr_db, seed,
                       noise.designed_stream())  # fmt: skip
    meta = {**plant.describe(), **data.meta}
    meta.update(
        {
            "wave": f"identification-{kind}",
            "kind": kind,
            **({"amplitude_g": amplitude} if unit == "m/s^2" else {f"amplitude_{unit}": amplitude}),
            "band_hz": list(band),
            "seed": seed,
            "snr_db": snr_db,
            "levels": list(levels) if levels is not None else None,
        }
    )
    return data.replace(meta=meta)


def _designed_input(
    kind: str,
    n: int,
    dt: float,
    band: tuple[float, float],
    amplitude: float,
    channels: int,
    seed: int,
) -> np.ndarray:
    """``n`` samples (n, channels) of the designed input ``kind`` of peak ``amplitude``
    (m/s²), independent on every channel: band-limited noise, a multisine or a PRBS."""
    if kind == "noise":
        return waves.band_limited_noise(
            n, dt, band, amplitude=amplitude, channels=channels, seed=seed
        )
    if kind == "multisine":
        return waves.multisine(n, dt, band, amplitude=amplitude, channels=channels, seed=seed)
    if kind == "prbs":
        return waves.prbs(n, dt, (0.0, band[1]), amplitude=amplitude, channels=channels, seed=seed)
    raise ValueError(f"kind must be one of {list(INPUTS)}; got {kind!r}")


def _level_envelope(
    levels: tuple[float, float],
    level_seconds: float,
    n: int,
    dt: float,
    channels: int,
    seed: int,
) -> np.ndarray:
    """A smooth envelope (n, channels) that holds a level for ``level_seconds``, the levels
    drawn log-uniformly between the fractions ``levels`` (independently per channel)."""
    lo, hi = (float(v) for v in levels)
    if not 0 < lo <= hi <= 1:
        raise ValueError(f"levels must satisfy 0 < low <= high <= 1; got {levels!r}")
    seg = max(1, round(level_seconds / dt))
    rng = np.random.default_rng([seed, 7])
    steps = 10 ** rng.uniform(np.log10(lo), np.log10(hi), size=(n // seg + 1, channels))
    import scipy.signal

    sos = scipy.signal.butter(2, 0.25 / level_seconds, fs=1.0 / dt, output="sos")
    envelope = scipy.signal.sosfiltfilt(sos, np.repeat(steps, seg, axis=0)[:n], axis=0)
    return np.clip(envelope, lo, hi)
