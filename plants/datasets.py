"""The paper's datasets: closed-loop dual-table responses to four earthquake waves.

:func:`paper_datasets` returns ``{wave: (train, test)}`` IOData pairs, where
``u`` are the two tables' reference accelerations and ``y`` their measured
accelerations (m/s²). Every estimator in a study is judged on exactly these.

The four waves (the seed's El Centro, Wenchuan, Taft and one artificial wave):

=============  =====================================  ======================
key            record (components)                    stands in for
=============  =====================================  ======================
``elcentro``   El Centro 1940, RSN6 180 (and 270)     —
``chichi``     Chi-Chi 1999, TCU045 N (and E)         Wenchuan 2008
``kobe``       Kobe 1995, Nishi-Akashi 000 (and 090)  Taft 1952
``artificial`` GB 50011-2010 spectrum-compatible      —
=============  =====================================  ======================

The real Taft and Wenchuan records are not obtainable here; every report
names the stand-ins as stand-ins.

**Sampling.** The seed's statements contradict each other: dt = 0.02 s
(50 Hz) and 40 s of simulation, yet 4000 points per run with the first 2000
for training and the last 2000 for testing. 40 s at dt = 0.01 s gives 4000
points; 50 Hz would give 2000. The defaults here are **dt = 0.01 s,
40 s, split at the half (2000 + 2000 samples)**; all three are settings,
recorded in every dataset's metadata.

**Processing of each record**, in order: baseline correction (velocity
polynomial, order 2); resampling to dt with an anti-aliasing filter; a 40 s
window starting 1 s before 1 % of the Arias intensity; zero-phase
4th-order Butterworth filters that band-limit the drive signal to the
table's operating range, a high-pass at ``highpass_hz`` (0.1 Hz by default)
that keeps the table within its stroke and a low-pass at ``lowpass_hz``
(``"auto"``: 15 Hz — the top of the band the table is tuned to reproduce —
or 0.4/dt when that is lower); 1 s cosine tapers at both
ends, so the tables start and end at rest;
optional scaling to ``pga`` (g).

**What the table does with it.** The references reach the controller as a
staircase held over each dt (the zero-order hold of the linear model's exact
discretisation), and the measured accelerations are recorded through an
anti-aliasing filter (:mod:`plants.recorder`). Together they delay the
measured response by about 13 ms at dt = 0.01 s, which is why the identity
baseline ŷ = u correlates at only 0.84-0.97 with y.

**Excitation modes.** ``delayed`` (default): table 2 gets the wave after a
wave-passage delay (``delay``, 0.05 s); ``same``: both tables get the same
signal (an ARX regressor is then rank-deficient: the two inputs cannot be
told apart); ``components``: table 1 the first, table 2 the second
horizontal component. In ``delayed`` mode the second reference is a shifted
copy of the first, so an ARX model whose input memory ``nk + nb - 1`` reaches
the delay (5 samples at the defaults) cannot tell the inputs apart either,
and says so.

**The artificial wave** has its strong phase from 4 to 30 s (envelope
``rise=0.1``, ``strong=0.75`` of 40 s), so that, as for the records, both
the training and the test half hold real motion.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.signal

from plants.dual_table import DualTable, StiffnessSchedule
from plants.nonlinear import NonlinearDualTable
from sysid import __version__, waves
from sysid.data import IOData, to_json
from sysid.exceptions import DataFormatError

__all__ = [
    "PAPER_WAVES",
    "DatasetConfig",
    "damage_scenario",
    "identification_data",
    "make_dataset",
    "paper_datasets",
    "wave_references",
]


@dataclass(frozen=True)
class PaperWave:
    label: str
    records: tuple[str, str] | None
    stands_in_for: str | None = None


PAPER_WAVES: dict[str, PaperWave] = {
    "elcentro": PaperWave("El Centro 1940 (RSN6)", ("elcentro-180", "elcentro-270")),
    "chichi": PaperWave(
        "Chi-Chi 1999 TCU045", ("chichi-tcu045-n", "chichi-tcu045-e"), "Wenchuan 2008"
    ),
    "kobe": PaperWave("Kobe 1995 Nishi-Akashi", ("kobe-nis000", "kobe-nis090"), "Taft 1952"),
    "artificial": PaperWave(
        "Artificial wave (GB 50011-2010, intensity 8, frequent, site II, group 1)", None
    ),
}

MODES = ("delayed", "same", "components")
PLANTS = ("linear", "nonlinear")


@dataclass(frozen=True)
class DatasetConfig:
    """Every setting that determines a dataset (module docstring for their meaning)."""

    dt: float = 0.01
    duration: float = 40.0
    split: float = 0.5
    mode: str = "delayed"
    delay: float = 0.05
    pga: float | None = None
    snr_db: float | None = None
    plant: str = "linear"
    stiffness: tuple[tuple[float, float], ...] | None = None
    highpass_hz: float | None = 0.1
    lowpass_hz: float | str | None = "auto"
    seed: int = 0
    artificial: dict[str, Any] = field(
        default_factory=lambda: {
            "intensity": 8,
            "level": "frequent",
            "site_class": "II",
            "group": 1,
            "rise": 0.1,
            "strong": 0.75,
        }
    )

    @property
    def lowpass(self) -> float | None:
        """The low-pass corner in Hz (resolving ``"auto"``)."""
        if self.lowpass_hz == "auto":
            return min(15.0, 0.4 / self.dt)
        return self.lowpass_hz  # type: ignore[return-value]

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
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {list(MODES)}; got {self.mode!r}")
        if self.plant not in PLANTS:
            raise ValueError(
                f"plant must be one of {list(PLANTS)} (or a plant object); got {self.plant!r}"
            )
        if not (isinstance(self.split, float) and 0 < self.split < 1) and not (
            isinstance(self.split, int) and not isinstance(self.split, bool) and self.split > 0
        ):
            raise ValueError(
                f"split must be a fraction in (0, 1) or a sample index; got {self.split!r}"
            )
        if not (isinstance(self.delay, (int, float)) and self.delay >= 0):
            raise ValueError(f"delay must be >= 0 s; got {self.delay!r}")
        if self.pga is not None and not (isinstance(self.pga, (int, float)) and self.pga > 0):
            raise ValueError(
                f"pga must be None (native) or a positive value in g; got {self.pga!r}"
            )
        if self.snr_db is not None and not isinstance(self.snr_db, (int, float)):
            raise ValueError(
                f"snr_db must be None (noise-free) or a number of dB; got {self.snr_db!r}"
            )
        for name in ("highpass_hz", "lowpass_hz"):
            v = self.lowpass if name == "lowpass_hz" else self.highpass_hz
            if v is not None and not (isinstance(v, (int, float)) and 0 < v < 0.5 / self.dt):
                raise ValueError(
                    f"{name} must be None or in (0, Nyquist = {0.5 / self.dt:g} Hz); got {v!r}"
                )
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"seed must be an integer; got {self.seed!r}")


def _taper(n: int, dt: float, seconds: float = 1.0) -> np.ndarray:
    m = min(n // 4, max(1, round(seconds / dt)))
    w = np.ones(n)
    ramp = 0.5 * (1 - np.cos(np.pi * np.arange(m) / m))
    w[:m] = ramp
    w[n - m :] = ramp[::-1]
    return w


def _process(gm: waves.GroundMotion, cfg: DatasetConfig, start: float) -> np.ndarray:
    g = gm.baseline_correct(2).resample(cfg.dt).window(start, cfg.duration)
    acc = np.array(g.acc)
    for kind, f in (("highpass", cfg.highpass_hz), ("lowpass", cfg.lowpass)):
        if f is not None:
            sos = scipy.signal.butter(4, f, kind, fs=1.0 / cfg.dt, output="sos")
            acc = scipy.signal.sosfiltfilt(sos, acc)
    return acc * _taper(acc.size, cfg.dt)


def _delayed(x: np.ndarray, delay: float, dt: float) -> np.ndarray:
    t = np.arange(x.size) * dt
    return np.interp(t - delay, t, x, left=0.0)


def wave_references(
    wave: str, config: DatasetConfig | None = None
) -> tuple[np.ndarray, dict[str, Any]]:
    """The two tables' reference accelerations (N, 2), m/s², for a paper wave, and metadata."""
    cfg = config or DatasetConfig()
    cfg.validate()
    if wave not in PAPER_WAVES:
        raise ValueError(f"unknown paper wave {wave!r}; available: {list(PAPER_WAVES)}")
    spec = PAPER_WAVES[wave]
    if spec.records is None:
        art = dict(cfg.artificial)
        first = waves.artificial_wave(cfg.duration, cfg.dt, seed=cfg.seed, **art)
        second = (
            waves.artificial_wave(cfg.duration, cfg.dt, seed=cfg.seed + 1, **art)
            if cfg.mode == "components"
            else None
        )
        start = 0.0
        sources = [first.name] + ([second.name] if second is not None else [])
        provenance = {"artificial": first.meta}
    else:
        first = waves.load(spec.records[0])
        second = waves.load(spec.records[1]) if cfg.mode == "components" else None
        start = first.strong_motion_start()
        sources = [first.name] + ([second.name] if second is not None else [])
        provenance = {g.name: g.meta for g in (first, second) if g is not None}
    a1 = _process(first, cfg, start)
    if cfg.mode == "same":
        a2 = a1.copy()
    elif cfg.mode == "delayed":
        a2 = _delayed(a1, cfg.delay, cfg.dt)
    else:
        a2 = _process(second, cfg, start)
    u = np.column_stack([a1, a2])
    if cfg.pga is not None:
        u *= cfg.pga * waves.G / np.max(np.abs(u))
    meta = {
        "wave": wave, "label": spec.label, "stands_in_for": spec.stands_in_for,
        "records": sources, "window_start_s": start, "mode": cfg.mode,
        "reference_pga_g": float(np.max(np.abs(u)) / waves.G), "provenance": provenance,
    }  # fmt: skip
    return u, meta


def _make_plant(plant: Any) -> DualTable | NonlinearDualTable:
    """A plant from ``"linear"``, ``"nonlinear"`` or a plant object."""
    if isinstance(plant, (DualTable, NonlinearDualTable)):
        return plant
    if plant == "linear":
        return DualTable()
    if plant == "nonlinear":
        return NonlinearDualTable()
    raise ValueError(
        f"plant must be one of {list(PLANTS)} or a DualTable / NonlinearDualTable; got {plant!r}"
    )


def make_dataset(wave: str, config: DatasetConfig | None = None, *, plant: Any = None) -> IOData:
    """The whole record of one wave (before the train/test split), with its full metadata."""
    cfg = config or DatasetConfig()
    u, meta = wave_references(wave, cfg)
    sim = _make_plant(cfg.plant if plant is None else plant)
    stiffness: StiffnessSchedule | None = cfg.stiffness
    data = sim.simulate(u, cfg.dt, stiffness=stiffness)
    y = np.array(data.y)
    if cfg.snr_db is not None:
        index = list(PAPER_WAVES).index(wave) if wave in PAPER_WAVES else 0
        rng = np.random.default_rng([cfg.seed, index, 7919])
        rms = np.sqrt(np.mean(y**2, axis=0))
        y = y + rng.standard_normal(y.shape) * rms * 10 ** (-cfg.snr_db / 20)
    info = dict(data.meta)
    info.update(meta)
    info.update({"config": _config_dict(cfg), "snr_db": cfg.snr_db, "package_version": __version__})
    return data.replace(y=y, meta=info)


def _config_dict(cfg: DatasetConfig) -> dict[str, Any]:
    d = asdict(cfg)
    d["stiffness"] = [list(p) for p in cfg.stiffness] if cfg.stiffness is not None else None
    return d


def _cache_path(cache_dir: Path, wave: str, cfg: DatasetConfig, plant: Any) -> Path:
    key = to_json(
        {
            "wave": wave,
            "config": _config_dict(cfg),
            "plant": plant.describe(),
            "version": __version__,
        }
    )
    digest = hashlib.sha256(key.encode()).hexdigest()[:16]
    return cache_dir / f"{wave}-{digest}.npz"


def paper_datasets(
    *,
    dt: float = 0.01,
    duration: float = 40.0,
    split: float | int = 0.5,
    mode: str = "delayed",
    delay: float = 0.05,
    pga: float | None = None,
    snr_db: float | None = None,
    plant: str | DualTable | NonlinearDualTable = "linear",
    stiffness: StiffnessSchedule | None = None,
    highpass_hz: float | None = 0.1,
    lowpass_hz: float | str | None = "auto",
    seed: int = 0,
    include: Sequence[str] | None = None,
    cache_dir: str | Path | None = None,
) -> dict[str, tuple[IOData, IOData]]:
    """``{wave: (train, test)}`` for the four paper waves (module docstring).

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
    plant : "linear", "nonlinear", or a plant object
    stiffness : damage schedule, optional
        ``[(t, factor), ...]``: the specimen link stiffness changes at t (s).
    highpass_hz, lowpass_hz : float or None
        Zero-phase band limits of the references (table stroke; operating band), Hz.
    seed : int
        Seeds the artificial wave and the measurement noise.
    include : sequence of str, optional
        A subset of :data:`PAPER_WAVES` (default: all four).
    cache_dir : path, optional
        Store each dataset as ``.npz`` with its metadata, and read it from
        there when the same settings are asked for again.
    """
    stiff = tuple((float(t), float(f)) for t, f in stiffness) if stiffness is not None else None
    plant_name = (
        plant
        if isinstance(plant, str)
        else ("nonlinear" if isinstance(plant, NonlinearDualTable) else "linear")
    )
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
    sim = _make_plant(plant)
    names = list(PAPER_WAVES) if include is None else list(include)
    unknown = [w for w in names if w not in PAPER_WAVES]
    if unknown:
        raise ValueError(f"unknown paper waves {unknown}; available: {list(PAPER_WAVES)}")
    out: dict[str, tuple[IOData, IOData]] = {}
    for wave in names:
        path = _cache_path(Path(cache_dir), wave, cfg, sim) if cache_dir is not None else None
        if path is not None and path.exists():
            try:
                data = IOData.load(path)
            except (DataFormatError, ValueError, OSError) as exc:
                raise DataFormatError(
                    f"cached dataset {path} is unreadable ({exc}); delete it to regenerate"
                ) from None
        else:
            data = make_dataset(wave, cfg, plant=sim)
            if path is not None:
                data.save(path)
        train, test = data.split(cfg.split)
        out[wave] = (train, test)
    return out


def identification_data(
    kind: str = "noise",
    *,
    dt: float = 0.01,
    duration: float = 40.0,
    amplitude: float = 0.3,
    band: tuple[float, float] = (0.2, 15.0),
    plant: str | DualTable | NonlinearDualTable = "linear",
    snr_db: float | None = None,
    stiffness: StiffnessSchedule | None = None,
    outputs: Sequence[str] = ("acc1", "acc2"),
    levels: tuple[float, float] | None = None,
    level_seconds: float = 2.0,
    seed: int = 0,
) -> IOData:
    """A designed identification experiment on the dual table (seed Section 3.1, step 1).

    Parameters
    ----------
    kind : {"noise", "multisine", "prbs"}
        Band-limited Gaussian noise, a Schroeder multisine, or a PRBS
        (:mod:`sysid.waves.idinput`), independent on the two tables.
    amplitude : float
        Peak reference acceleration, g (default 0.3 g, the waves' range).
    band : (float, float)
        Pass band, Hz (a PRBS uses ``(0, band[1])``).
    stiffness : damage schedule, optional
        ``[(t, factor), ...]``: the specimen link stiffness changes at t (s).
    outputs : sequence of str
        Measured signals (:data:`plants.dual_table.SIGNALS`); default the two
        table accelerations.
    levels : (float, float), optional
        Cover a range of amplitudes, not only the peak: the signal is
        modulated by a smooth envelope that holds a level for ``level_seconds``,
        the levels drawn log-uniformly between these fractions of
        ``amplitude`` (independently per table). Earthquake records spend most
        of their time far below their peak — the codas of the test halves are
        at a few percent — and a model trained at one amplitude only may not
        know what the system does at small ones.
    """
    n = round(duration / dt)
    a = amplitude * waves.G
    if kind == "noise":
        u = waves.band_limited_noise(n, dt, band, amplitude=a, channels=2, seed=seed)
    elif kind == "multisine":
        u = waves.multisine(n, dt, band, amplitude=a, channels=2, seed=seed)
    elif kind == "prbs":
        u = waves.prbs(n, dt, (0.0, band[1]), amplitude=a, channels=2, seed=seed)
    else:
        raise ValueError(f"kind must be 'noise', 'multisine' or 'prbs'; got {kind!r}")
    if levels is not None:
        lo, hi = (float(v) for v in levels)
        if not 0 < lo <= hi <= 1:
            raise ValueError(f"levels must satisfy 0 < low <= high <= 1; got {levels!r}")
        seg = max(1, round(level_seconds / dt))
        rng = np.random.default_rng([seed, 7])
        steps = 10 ** rng.uniform(np.log10(lo), np.log10(hi), size=(n // seg + 1, 2))
        sos = scipy.signal.butter(2, 0.25 / level_seconds, fs=1.0 / dt, output="sos")
        envelope = scipy.signal.sosfiltfilt(sos, np.repeat(steps, seg, axis=0)[:n], axis=0)
        u = u * np.clip(envelope, lo, hi)
    u = u * _taper(n, dt)[:, None]
    data = _make_plant(plant).simulate(u, dt, stiffness=stiffness, outputs=outputs)
    y = np.array(data.y)
    if snr_db is not None:
        rng = np.random.default_rng([seed, 104729])
        y = y + rng.standard_normal(y.shape) * np.sqrt(np.mean(y**2, axis=0)) * 10 ** (-snr_db / 20)
    meta = dict(data.meta)
    meta.update(
        {
            "wave": f"identification-{kind}",
            "kind": kind,
            "amplitude_g": amplitude,
            "band_hz": list(band),
            "seed": seed,
            "snr_db": snr_db,
            "levels": list(levels) if levels is not None else None,
        }
    )
    return data.replace(y=y, meta=meta)


def damage_scenario(
    drop: float = 0.3,
    at: float = 0.5,
    *,
    duration: float = 80.0,
    dt: float = 0.01,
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
