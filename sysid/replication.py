"""Drive-signal iteration: making a table replicate a target with an identified model.

A shaking-table lab identifies its table to make it reproduce an earthquake.
Offline iterative control (the standard practice of table controllers)
starts from the model's inverse and corrects the drive signals from what the
table did, iteration by iteration, in the frequency domain:

.. math::

    D_0 = \\hat H^{+} T, \\qquad D_{k+1} = D_k + \\alpha\\, \\hat H^{+} (T - A_k),

with ``T`` the target accelerations of every table, ``A_k`` those measured
with the drive ``D_k`` (sensor noise included), ``α`` the gain and
``Ĥ⁺`` the regularised inverse of the identified ny × nu frequency response:

.. math::

    \\hat H^{+} = (\\hat H^{H} \\hat H + \\varepsilon\\, \\sigma(f)^2 I)^{-1} \\hat H^{H},

where ε = :data:`REGULARISATION` (1e-3) and ``σ(f) = max(σ_max(f), σ̃)``:
``σ_max(f)`` is Ĥ's largest singular value at f, ``σ̃`` its median over the
frequencies (the model's typical gain). The rule: a direction whose gain is
below √ε ≈ 3 % of the larger of the two is corrected only in part, so the
drive does not chase what the model says the table can barely make — above
its bandwidth (σ_max(f) ≪ σ̃), or along a direction a model cannot tell
from another (two paths identified from delayed copies of one input). Frequencies where Ĥ is not
known are not corrected: where the input did not excite, and where a
measured response is weak — an output's multiple coherence below
:data:`MIN_COHERENCE` (0.5), where the noise explains more of it than the
inputs and the estimate's phase may be off by 90° or more, so that a
correction would grow the error; an identified model is known where its
training inputs excited the table and, given the target, also wherever the
target holds its energy (the union) (:func:`target_band`, all but :data:`TARGET_RESIDUAL_DB`),
so the band never leaves out more of the target than that
(:func:`band_floor_db` says how much it leaves out). The error is
zero-padded to twice its length before the transform, so the correction is
a linear (not circular) filtering of it.
With Ĥ = H (the true model) and a record long enough for the table's
transients to die out, the error at each frequency shrinks per iteration by
``1 − α σ²/(σ² + λ)`` along each singular direction (σ its gain, λ = ε σ(f)²);
on a finite record the ends, where the drive would have to start before the
record or the table to stop after it, leave a part that no iteration
removes (a few dB per iteration on El Centro with the true model).

With sensor noise of the given SNR, each correction carries the last
measurement's noise into the drive, scaled by α: an exact inverse that keeps
iterating settles at a clean error of −SNR + 10 log10(α/(2 − α)) dB
(:func:`noise_floor_db`: −SNR at α = 1, 4.8 dB below it at α = 0.5), and a
model inverted in a narrower band carries less of the noise — which is why
a model is compared with the true model inverted in the same band
(:meth:`ModelResponse.in_band_of`) at the same settings.

The iteration stops when every table's measured error is at or below the
tolerance (dB, seed Eq. 17 against the target), when the error did not fall
in :data:`GROWTH_STOP` iterations in a row (unless ``stop_on_growth=False``;
it has *diverged* when it ends more than :data:`DIVERGENCE_DB` above its
best and above the noise floor),
when the plant refuses a drive
(:class:`~sysid.exceptions.PlantLimitError`: the plant runs within its
limits, :meth:`~sysid.plant.Plant.with_limits`, so a drive that would take a
table past its stroke or velocity, or saturate its servo-valve, is refused,
as a lab refuses it — a refused correction is first applied again at half
the gain, up to :data:`BACKOFF` times), or after the given number of
iterations (``stop_early=False``: only a refusal stops it).

Each iteration is scored as a lab reads it (:class:`ReplicationMetrics`),
against the measured and against the noise-free accelerations; the result
gives the cross-talk of the final drives (what one table's drive alone puts
on the other tables) and the iterations to a tolerance. Computing
(:func:`replicate`) is apart from plotting (:func:`replication_plot`).

Example
-------
>>> from sysid.replication import ModelResponse, replicate
>>> model = ModelResponse.from_plant(plant, dt)              # doctest: +SKIP
>>> result = replicate(plant, target, dt, model, snr_db=40)  # doctest: +SKIP
>>> print(result.summary())                                  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from sysid import metrics
from sysid.data import IOData
from sysid.exceptions import PlantLimitError
from sysid.excitation import EXCITED_POWER, excited
from sysid.noise import iteration_stream, noisy
from sysid.plant import Plant
from sysid.waves.spectrum import response_spectrum

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from sysid.estimator import Estimator
    from sysid.frequency import FrequencyResponseEstimate
    from sysid.models.base import LinearModel

__all__ = [
    "BACKOFF",
    "DIVERGENCE_DB",
    "EXCITED_POWER",
    "GROWTH_STOP",
    "MIN_COHERENCE",
    "NOISE_MARGIN_DB",
    "REGULARISATION",
    "TARGET_RESIDUAL_DB",
    "Iteration",
    "ModelResponse",
    "ReplicationMetrics",
    "ReplicationResult",
    "band_floor_db",
    "excited",
    "noise_floor_db",
    "regularised_inverse",
    "replicate",
    "replication_metrics",
    "replication_plot",
    "target_band",
]

#: ε of the regularised inverse (module docstring): gains below √ε of the largest are damped.
REGULARISATION = 1e-3
#: A refused correction is applied again at half the gain, at most this many times.
BACKOFF = 3
#: The iteration stops after the error did not fall in this many iterations in a row.
GROWTH_STOP = 2
#: An iteration that ends this many dB above its best error has diverged.
DIVERGENCE_DB = 1.0
#: A measured error within this many dB of the noise floor (−SNR) is noise, not divergence
#: (a correction with gain 1 copies the last noise draw into the drive: a perfect iteration's
#: measured error sits 3 dB above −SNR).
NOISE_MARGIN_DB = 6.0
#: A measured response is known (and corrected) only where every output's multiple coherence is at
#: least this: the inputs explain at least as much of the output as the noise does.
MIN_COHERENCE = 0.5
#: The band of a target (:func:`target_band`) holds all of its energy but this much (dB rel its
#: own): a drive not corrected outside it misses at most this much of the target.
TARGET_RESIDUAL_DB = -40.0
#: Periods (s) of the response-spectrum error: 0.05-2 s, the band of a specimen on the tables.
SPECTRUM_PERIODS = (0.05, 2.0)


def _fine_grid(dt: float) -> np.ndarray:
    """The 4097 frequencies (Hz) from 0 to Nyquist a model's own response is given on."""
    return np.linspace(0.0, 0.5 / dt, 4097)


@dataclass(frozen=True)
class ModelResponse:
    """The identified frequency response Ĥ (F, ny, nu) a drive iteration inverts.

    ``freqs`` in Hz; ``G`` NaN where the model does not know the response.
    ``source`` says where it came from, in words.

    Parameters
    ----------
    name : str
        The model's name (in summaries and plots).
    freqs : ndarray, shape (F,)
        Frequencies, Hz, ascending.
    G : ndarray of complex, shape (F, ny, nu)
        The response at ``freqs``; NaN where it is not known.
    source : str
        Where the response came from, in words.

    Raises
    ------
    ValueError
        ``G`` not of shape (F, ny, nu) with F the number of frequencies.
    """

    name: str
    freqs: np.ndarray
    G: np.ndarray
    source: str

    def __post_init__(self) -> None:
        G = np.asarray(self.G)
        if G.ndim != 3 or G.shape[0] != np.asarray(self.freqs).shape[0]:
            raise ValueError(
                f"ModelResponse {self.name!r}: G must be (F, ny, nu) with F = len(freqs) = "
                f"{np.asarray(self.freqs).shape[0]}; got shape {G.shape}"
            )

    def at(self, freqs_hz: np.ndarray) -> np.ndarray:
        """Ĥ at ``freqs_hz`` by linear interpolation between known neighbours (NaN where either
        neighbour is unknown, and outside the known frequencies).

        Parameters
        ----------
        freqs_hz : array_like, shape (Q,)
            Frequencies, Hz.

        Returns
        -------
        ndarray of complex, shape (Q, ny, nu)
            The interpolated response (real and imaginary parts interpolated apart).
        """
        f = np.asarray(self.freqs, dtype=float)
        q = np.asarray(freqs_hz, dtype=float)
        out = np.full((len(q), *self.G.shape[1:]), np.nan, dtype=complex)
        left = np.clip(np.searchsorted(f, q, side="right") - 1, 0, len(f) - 1)
        right = np.clip(left + 1, 0, len(f) - 1)
        exact = np.isclose(f[left], q, rtol=0.0, atol=1e-12 * max(f[-1], 1.0))
        inside = (q >= f[0]) & (q <= f[-1])
        for i in range(self.G.shape[1]):
            for j in range(self.G.shape[2]):
                g = self.G[:, i, j]
                ok = np.isfinite(g)
                if ok.sum() < 2:
                    continue
                known = inside & ok[left] & (ok[right] | exact)
                re = np.interp(q[known], f[ok], g[ok].real)
                im = np.interp(q[known], f[ok], g[ok].imag)
                out[known, i, j] = re + 1j * im
        return out

    @classmethod
    def from_plant(cls, plant: Plant, dt: float, name: str = "true model") -> ModelResponse:
        """The plant's own response (a nonlinear plant's linearisation's) on a fine grid.

        Parameters
        ----------
        plant : Plant
            The plant; its :meth:`~sysid.plant.Plant.linearization` gives the response.
        dt : float
            Sample interval, s: the response is given on 4097 frequencies from 0 to the
            Nyquist frequency ``0.5 / dt``.
        name : str, default "true model"
            The response's name.

        Returns
        -------
        ModelResponse
            Known at every frequency.

        Raises
        ------
        ValueError
            The plant has no frequency response (no linearisation).
        """
        linear = plant.linearization()
        freqs = _fine_grid(dt)
        G = None if linear is None else linear.true_frequency_response(freqs, dt)
        if G is None:
            raise ValueError(f"{type(plant).__name__} has no frequency response to invert")
        source = "the plant's response" if plant.is_linear else "the plant's linearisation"
        return cls(name, freqs, np.asarray(G), source)

    @classmethod
    def from_estimate(
        cls,
        estimate: FrequencyResponseEstimate,
        name: str = "measured FRF",
        min_coherence: float = MIN_COHERENCE,
    ) -> ModelResponse:
        """A nonparametric estimate (:func:`sysid.frequency.frequency_response_estimate`),
        known only where every output's multiple coherence is at least ``min_coherence``.

        Below it the inputs explain less of the output than the noise does,
        the estimate's phase can be off by 90° and more, and a correction
        there grows the error instead of shrinking it: such frequencies are
        not corrected (as where the input did not excite at all).

        Parameters
        ----------
        estimate : FrequencyResponseEstimate
            The measured response.
        name : str, default "measured FRF"
            The response's name.
        min_coherence : float, default MIN_COHERENCE
            Least multiple coherence of every output at a known frequency.

        Returns
        -------
        ModelResponse
            The estimate, NaN where it is weak (and where it was NaN already).
        """
        source = f"{estimate.method} estimate, {estimate.n_segments} segments of {estimate.nperseg}"
        strong = np.min(np.asarray(estimate.multiple_coherence), axis=1) >= min_coherence
        return cls(name, np.asarray(estimate.freqs), np.asarray(estimate.G), source).within(
            strong, f"where every output's multiple coherence is at least {min_coherence:g}"
        )

    def within(self, known: np.ndarray, why: str) -> ModelResponse:
        """This response, unknown (NaN, so not corrected) where ``known`` (F,) is False.

        Parameters
        ----------
        known : array_like of bool, shape (F,)
            Where the response stays known, one per frequency of ``freqs``.
        why : str
            The reason, appended to ``source``.

        Returns
        -------
        ModelResponse
            A new response of the same name.
        """
        G = np.array(self.G, dtype=complex)
        G[~np.asarray(known, dtype=bool)] = np.nan
        return ModelResponse(self.name, self.freqs, G, f"{self.source}, {why}")

    def known_at(self, freqs_hz: np.ndarray) -> np.ndarray:
        """Where (bool, one per frequency of ``freqs_hz``, Hz) this response is known on every
        path (:meth:`at` is finite): the band a drive iteration inverts it in.

        Parameters
        ----------
        freqs_hz : array_like, shape (Q,)
            Frequencies, Hz.

        Returns
        -------
        ndarray of bool, shape (Q,)
            Whether the response is known there.
        """
        return np.asarray(np.all(np.isfinite(self.at(freqs_hz)), axis=(1, 2)))

    def in_band_of(self, other: ModelResponse) -> ModelResponse:
        """This response, known only where ``other`` is too: the true model inverted in an
        identified model's band, so that the two are compared under the same mask.

        Parameters
        ----------
        other : ModelResponse
            The response whose band is taken.

        Returns
        -------
        ModelResponse
            This response, NaN wherever either is not known.
        """
        return self.within(self.known_at(self.freqs) & other.known_at(self.freqs),
                           f"in the band of {other.name}")  # fmt: skip

    @classmethod
    def from_estimator(
        cls,
        estimator: Estimator,
        dt: float,
        *,
        name: str | None = None,
        amplitude: float = 1.0,
        duration: float = 120.0,
        seed: int = 0,
        trained_on: IOData | Sequence[IOData] | None = None,
        target: np.ndarray | None = None,
    ) -> ModelResponse:
        """A fitted estimator's response: its own (an LTI model), or its linearisation.

        An LTI model (tag ``lti_model``) gives its frequency response. Any other
        (the LSTM) is linearised where it works: it simulates white noise of
        rms ``amplitude`` (the unit of its inputs) for ``duration`` s and the
        H1 estimate of that simulation is its response. Given the data it
        was ``trained_on``, the response is known only where those inputs
        excited the table (:func:`excited`): elsewhere the model is an
        extrapolation, and the iteration does not correct there — unless a
        ``target`` (N, ny) accelerations sampled at ``dt``) is given: the model
        is then inverted in the union of its training band and the target's
        own (:func:`target_band`), so that the target lies inside the band and a
        drive misses at most :data:`TARGET_RESIDUAL_DB` of it for want of a
        band. Where the target has energy the training inputs did not
        excite, the model's own extrapolation is what the drive gets: the
        result depends on the model, not on the band.

        Parameters
        ----------
        estimator : Estimator
            A fitted estimator.
        dt : float
            Sample interval, s, of the response's frequency grid (and of the white noise
            an estimator without an LTI model simulates).
        name : str, optional
            The response's name; default the estimator's class name.
        amplitude : float, default 1.0
            Rms of the white-noise input of a linearisation, in the inputs' unit.
        duration : float, default 120.0
            Length of that white noise, s.
        seed : int, default 0
            Seed of that white noise.
        trained_on : IOData or sequence of IOData, optional
            The data the model was trained on: the response is then known only where
            their inputs excited the table (:func:`excited`). Default: known wherever
            the model gives it.
        target : ndarray, shape (N, ny), optional
            With ``trained_on``: target accelerations; the response is then known in
            the union of the training band and the target's (:func:`target_band`).

        Returns
        -------
        ModelResponse
            An LTI model's response on 4097 frequencies from 0 to the Nyquist frequency
            of ``dt``; a linearisation on the H1 estimate's frequencies.

        Raises
        ------
        ValueError
            The simulation of white noise is not finite (an unstable model).
        """
        label = name or type(estimator).__name__
        model = cls._of_estimator(estimator, dt, label, amplitude, duration, seed)
        return model._known_where(trained_on, target, dt)

    @classmethod
    def from_model(
        cls,
        model: LinearModel,
        *,
        name: str | None = None,
        trained_on: IOData | Sequence[IOData] | None = None,
        target: np.ndarray | None = None,
    ) -> ModelResponse:
        """A fitted linear model's frequency response (:mod:`sysid.models`), at its own dt.

        ``trained_on`` and ``target`` limit where it is known, as for
        :meth:`from_estimator` (which calls this for an estimator whose
        ``model_`` is linear).

        Parameters
        ----------
        model : LinearModel
            A fitted linear model.
        name : str, optional
            The response's name; default the model's class name.
        trained_on : IOData or sequence of IOData, optional
            The data the model was trained on: the response is then known only where
            their inputs excited the table (:func:`excited`). Default: known wherever
            the model gives it.
        target : ndarray, shape (N, ny), optional
            With ``trained_on``: target accelerations; the response is then known in
            the union of the training band and the target's (:func:`target_band`).

        Returns
        -------
        ModelResponse
            The model's response on 4097 frequencies from 0 to its Nyquist frequency.
        """
        freqs = _fine_grid(model.dt)
        G = np.asarray(model.frequency_response(freqs))
        response = cls(name or type(model).__name__, freqs, G, "the model's frequency response")
        return response._known_where(trained_on, target, model.dt)

    def _known_where(
        self, trained_on: IOData | Sequence[IOData] | None, target: np.ndarray | None, dt: float
    ) -> ModelResponse:
        """This response, known only where the training inputs (or the target) had power."""
        model = self
        if trained_on is None:
            return model
        why = f"where its training inputs held at least {EXCITED_POWER:g} of their peak power"
        known = excited(trained_on, model.freqs)
        if target is not None:
            known = known | target_band(target, dt, model.freqs)
            why += f" or the target holds its energy (all but {TARGET_RESIDUAL_DB:g} dB)"
        return model.within(known, why)

    @classmethod
    def _of_estimator(
        cls, estimator: Estimator, dt: float, label: str, amplitude: float, duration: float,
        seed: int,
    ) -> ModelResponse:  # fmt: skip
        freqs = _fine_grid(dt)
        if estimator.__sysid_tags__().lti_model:
            linear = estimator._linear_model()
            if linear is not None and linear.dt == dt:
                return cls.from_model(linear, name=label)
            G = np.asarray(estimator.frequency_response(freqs))
            return cls(label, freqs, G, "the model's frequency response")
        from sysid.frequency import frequency_response_estimate

        nu = len(estimator.input_names_)
        ny = len(estimator.output_names_)
        rng = np.random.default_rng(seed)
        u = amplitude * rng.standard_normal((round(duration / dt), nu))
        probe = IOData(u=u, y=np.zeros((len(u), ny)), dt=dt)
        y = np.asarray(estimator.predict(probe, horizon=None))
        if not np.all(np.isfinite(y)):
            raise ValueError(
                f"{label}: its simulation of white noise is not finite (an unstable model), so "
                "it has no linearisation to invert"
            )
        estimate = frequency_response_estimate(probe.replace(y=y))
        source = f"H1 estimate of its simulation of white noise (rms {amplitude:g})"
        return cls(label, np.asarray(estimate.freqs), np.asarray(estimate.G), source)


def _target_power(target: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The frequencies (Hz) of the zero-padded transform a drive iteration uses (2N points) and
    the target's power there, per table (F, ny)."""
    t = np.asarray(target, dtype=float)
    m = 2 * t.shape[0]
    return np.fft.rfftfreq(m, dt), np.abs(np.fft.rfft(t, n=m, axis=0)) ** 2


def target_band(
    target: np.ndarray, dt: float, freqs_hz: np.ndarray, residual_db: float = TARGET_RESIDUAL_DB
) -> np.ndarray:
    """Where (bool per frequency of ``freqs_hz``, Hz) ``target`` (N, ny; sampled at ``dt`` s)
    holds its energy: every table's strongest frequencies that together hold all of its energy
    but ``residual_db`` (dB rel the table's own), a frequency of ``freqs_hz`` counting in when
    the nearest frequency of the target's transform does.

    Parameters
    ----------
    target : ndarray, shape (N, ny)
        Target accelerations of every table.
    dt : float
        Sample interval, s.
    freqs_hz : array_like, shape (Q,)
        Frequencies, Hz.
    residual_db : float, default TARGET_RESIDUAL_DB
        Share of each table's energy left outside the band, dB (-40 dB: 0.01 %).

    Returns
    -------
    ndarray of bool, shape (Q,)
        Whether each frequency is in the band of some table.
    """
    f, power = _target_power(target, dt)
    inside = np.zeros(len(f), dtype=bool)
    share = 10.0 ** (residual_db / 10.0)
    for p in power.T:
        order = np.argsort(p)  # weakest first: leave out the weakest while they hold < share
        left_out = np.cumsum(p[order]) <= share * p.sum()
        inside[order[~left_out]] = True
    q = np.asarray(freqs_hz, dtype=float)
    nearest = np.clip(np.rint(q / (f[1] - f[0])).astype(int), 0, len(f) - 1)
    return inside[nearest]


def band_floor_db(model: ModelResponse, target: np.ndarray, dt: float) -> np.ndarray:
    """Per table, the target's energy where ``model`` is not known (dB rel the table's whole,
    -inf where it is known everywhere): what a drive iteration with it never corrects, so
    (on a linear plant) a floor below which its error cannot go for want of a band.

    Parameters
    ----------
    model : ModelResponse
        The response a drive iteration inverts.
    target : ndarray, shape (N, ny)
        Target accelerations of every table.
    dt : float
        Sample interval, s.

    Returns
    -------
    ndarray, shape (ny,)
        The energy outside the model's band, dB rel each table's.
    """
    f, power = _target_power(target, dt)
    out = power[~model.known_at(f)].sum(axis=0) / power.sum(axis=0)
    with np.errstate(divide="ignore"):
        return np.asarray(10.0 * np.log10(out))


def noise_floor_db(snr_db: float | None, gain: float) -> float:
    """The clean error (dB rel the target) at which an exact inverse settles when it keeps
    iterating at ``gain`` with sensor noise of ``snr_db`` (dB; None: noise-free, -inf): each
    correction adds α times the last noise draw, so the drive's noise has the variance
    α²/(1 − (1 − α)²) = α/(2 − α) times the noise's.

    Parameters
    ----------
    snr_db : float or None
        Signal-to-noise ratio of the sensors, dB; None for noise-free measurements.
    gain : float
        The iteration's gain α in (0, 1].

    Returns
    -------
    float
        ``-snr_db + 10 log10(α / (2 - α))``, dB; -inf without noise.
    """
    if snr_db is None:
        return -np.inf
    return float(-snr_db + 10.0 * np.log10(gain / (2.0 - gain)))


def regularised_inverse(G: np.ndarray, regularisation: float = REGULARISATION) -> np.ndarray:
    """``(ĜᴴĜ + λ(f) I)⁻¹ Ĝᴴ`` (F, nu, ny) of ``G`` (F, ny, nu); 0 where G is unknown.

    ``λ(f) = ε max(σ_max(f), σ̃)²`` (module docstring): ``σ_max(f)`` is Ĝ's
    largest singular value at f and ``σ̃`` its median over the known
    frequencies, the model's typical gain.

    Parameters
    ----------
    G : array_like of complex, shape (F, ny, nu)
        The identified response; a frequency with any NaN is unknown.
    regularisation : float, default REGULARISATION
        ε of the module docstring.

    Returns
    -------
    ndarray of complex, shape (F, nu, ny)
        The regularised inverse at each frequency; 0 where ``G`` is unknown.
    """
    G = np.asarray(G, dtype=complex)
    known = np.all(np.isfinite(G), axis=(1, 2))
    out = np.zeros((G.shape[0], G.shape[2], G.shape[1]), dtype=complex)
    if not known.any():
        return out
    Gk = G[known]
    sigma = np.linalg.svd(Gk, compute_uv=False)[:, 0]
    lam = regularisation * np.maximum(sigma, float(np.median(sigma))) ** 2
    Gh = np.conj(np.swapaxes(Gk, 1, 2))
    eye = np.eye(G.shape[2])
    out[known] = np.linalg.solve(Gh @ Gk + lam[:, None, None] * eye, Gh)
    return out


@dataclass(frozen=True)
class ReplicationMetrics:
    """How well accelerations replicate a target, per table (arrays of length ny).

    ``rms_db``: 20 log10(rms(a − t)/rms(t)) (seed Eq. 17); ``correlation``
    (seed Eq. 18); ``peak_error_pct``: 100 (max|a| − max|t|)/max|t|;
    ``spectrum_error_db``: 20 log10 of the rms over :data:`SPECTRUM_PERIODS`
    (40 log-spaced periods) of the 5 %-damped pseudo-acceleration spectra's
    difference, relative to the target's.

    Parameters
    ----------
    rms_db : ndarray, shape (ny,)
        Relative RMS error, dB (seed Eq. 17).
    correlation : ndarray, shape (ny,)
        Waveform correlation (seed Eq. 18).
    peak_error_pct : ndarray, shape (ny,)
        Error of the peak acceleration, % of the target's peak.
    spectrum_error_db : ndarray, shape (ny,)
        Error of the 5 %-damped response spectrum over 0.05-2 s, dB rel the target's.
    """

    rms_db: np.ndarray
    correlation: np.ndarray
    peak_error_pct: np.ndarray
    spectrum_error_db: np.ndarray


def replication_metrics(achieved: np.ndarray, target: np.ndarray, dt: float) -> ReplicationMetrics:
    """:class:`ReplicationMetrics` of ``achieved`` (N, ny) against ``target`` (N, ny).

    Parameters
    ----------
    achieved : array_like, shape (N, ny)
        Accelerations the tables made.
    target : array_like, shape (N, ny)
        Target accelerations, in the same unit.
    dt : float
        Sample interval, s (for the response spectra).

    Returns
    -------
    ReplicationMetrics
        The four scores per table.
    """
    t = np.asarray(target, dtype=float)
    return _metrics(np.asarray(achieved, dtype=float), t, dt, _spectra(t, dt))


def _spectra(x: np.ndarray, dt: float) -> np.ndarray:
    """The 5 %-damped response spectra (ny, periods) of each column of ``x`` over
    :data:`SPECTRUM_PERIODS`."""
    periods = np.geomspace(*SPECTRUM_PERIODS, 40)
    return np.array([response_spectrum(x[:, i], dt, periods).sa for i in range(x.shape[1])])


def _metrics(a: np.ndarray, t: np.ndarray, dt: float, sa_t: np.ndarray) -> ReplicationMetrics:
    """:func:`replication_metrics` with the target's spectra ``sa_t`` given (computed once)."""
    with np.errstate(all="ignore"):
        rms_db = np.atleast_1d(metrics.rmse_db(t, a))
        corr = np.atleast_1d(metrics.correlation(t, a))
        peak_t = np.max(np.abs(t), axis=0)
        peak = 100 * (np.max(np.abs(a), axis=0) - peak_t) / peak_t
        spectrum = 20 * np.log10(
            np.sqrt(np.mean((_spectra(a, dt) - sa_t) ** 2, axis=1))
            / np.sqrt(np.mean(sa_t**2, axis=1))
        )
    return ReplicationMetrics(rms_db, corr, peak, spectrum)


@dataclass(frozen=True)
class Iteration:
    """One drive and what the table did with it.

    ``index`` 0 is the model's inverse applied to the target; ``measured``
    carries the sensor noise, ``clean`` is the table's own motion.

    Parameters
    ----------
    index : int
        Iteration number, 0 for the model's inverse of the target.
    drive : ndarray, shape (N, nu)
        The drive signals applied.
    measured : ndarray, shape (N, ny)
        Measured accelerations, sensor noise included.
    clean : ndarray, shape (N, ny)
        The tables' accelerations without the sensor noise.
    scores : ReplicationMetrics
        Of ``measured`` against the target.
    clean_scores : ReplicationMetrics
        Of ``clean`` against the target.
    """

    index: int
    drive: np.ndarray
    measured: np.ndarray
    clean: np.ndarray
    scores: ReplicationMetrics
    clean_scores: ReplicationMetrics


@dataclass(frozen=True)
class ReplicationResult:
    """The iterations of :func:`replicate` and why they stopped.

    ``crosstalk_db`` (ny, nu): for the last drive, 20 log10 of the rms of
    table i's acceleration with only drive j applied, relative to table i's
    target (NaN on the diagonal; exact for a linear plant, an estimate of a
    nonlinear one's): the coupling a lab reads off its test, which the drives
    of table j put on table i. ``converged``: the last iteration's measured
    error is within the tolerance on every table.

    Parameters
    ----------
    model : str
        The name of the model response inverted.
    target : ndarray, shape (N, ny)
        Target accelerations.
    dt : float
        Sample interval, s.
    iterations : tuple of Iteration
        The iterations run, in order.
    stop_reason : str
        Why they stopped, in words.
    converged : bool
        Whether the last measured error is within the tolerance on every table.
    tolerance_db : float
        The tolerance, dB rel the target.
    gain : float
        The gain α of the corrections.
    regularisation : float
        ε of the regularised inverse.
    snr_db : float or None
        Sensor signal-to-noise ratio, dB; None for none.
    crosstalk_db : ndarray, shape (ny, nu)
        Cross-talk of the last drive, dB (above).
    table_names : tuple of str, optional
        The tables' (outputs') names.
    """

    model: str
    target: np.ndarray
    dt: float
    iterations: tuple[Iteration, ...]
    stop_reason: str
    converged: bool
    tolerance_db: float
    gain: float
    regularisation: float
    snr_db: float | None
    crosstalk_db: np.ndarray
    table_names: tuple[str, ...] = field(default=())

    @property
    def errors_db(self) -> np.ndarray:
        """Measured RMS error (dB) per iteration and table, (K, ny)."""
        return np.array([it.scores.rms_db for it in self.iterations])

    @property
    def clean_errors_db(self) -> np.ndarray:
        """Noise-free RMS error (dB) per iteration and table, (K, ny)."""
        return np.array([it.clean_scores.rms_db for it in self.iterations])

    @property
    def outcome(self) -> str:
        """``converged`` (the tolerance was reached), ``diverged`` (the last error is more than
        :data:`DIVERGENCE_DB` above the best and more than :data:`NOISE_MARGIN_DB` above the
        noise floor −SNR, where the measured error of a perfect drive sits), ``refused`` (the
        plant refused a drive) or ``not converged``."""
        if self.converged:
            return "converged"
        if self.stop_reason.startswith("the plant refused"):
            return "refused"
        worst = [float(np.max(e)) for e in self.errors_db]
        floor = -np.inf if self.snr_db is None else -self.snr_db + NOISE_MARGIN_DB
        if not np.isfinite(worst[-1]) or worst[-1] > max(min(worst) + DIVERGENCE_DB, floor):
            return "diverged"
        return "not converged"

    @property
    def best(self) -> Iteration:
        """The iteration with the lowest worst-table measured error."""
        worst = [float(np.max(e)) if np.all(np.isfinite(e)) else np.inf for e in self.errors_db]
        return self.iterations[int(np.argmin(worst))]

    def iterations_to(self, tolerance_db: float) -> int | None:
        """The first iteration whose measured error is at most ``tolerance_db`` on every table.

        Parameters
        ----------
        tolerance_db : float
            Error, dB rel the target.

        Returns
        -------
        int or None
            The iteration's index; None if none reached it.
        """
        for it in self.iterations:
            if np.all(it.scores.rms_db <= tolerance_db):
                return it.index
        return None

    def summary(self) -> str:
        """A table of the iterations a student can read.

        Returns
        -------
        str
            The settings, one line per iteration (measured and clean error, dB, and
            correlation per table), the outcome and the cross-talk.
        """
        names = self.table_names or tuple(f"table {i + 1}" for i in range(self.target.shape[1]))
        noise = "none" if self.snr_db is None else f"{self.snr_db:g} dB SNR"
        lines = [
            f"Drive iteration with {self.model}: gain {self.gain:g}, regularisation "
            f"{self.regularisation:g}, sensor noise {noise}, tolerance {self.tolerance_db:g} dB",
            "iteration | " + " | ".join(f"{n} dB (clean) corr" for n in names),
        ]
        for it in self.iterations:
            cells = [
                f"{it.scores.rms_db[i]:7.1f} ({it.clean_scores.rms_db[i]:.1f}) "
                f"{it.scores.correlation[i]:.4f}"
                for i in range(len(names))
            ]
            lines.append(f"{it.index:9d} | " + " | ".join(cells))
        lines.append(f"{self.outcome}: {self.stop_reason}")
        for i, name in enumerate(names):
            others = [
                f"{self.crosstalk_db[i, j]:.1f} dB from drive {j + 1}"
                for j in range(self.crosstalk_db.shape[1])
                if j != i and np.isfinite(self.crosstalk_db[i, j])
            ]
            if others:
                lines.append(f"cross-talk on {name}: " + ", ".join(others))
        return "\n".join(lines)


def _measure(
    plant: Plant, drive: np.ndarray, dt: float, snr_db: float | None, seed: int, k: int
) -> tuple[np.ndarray, np.ndarray]:
    """The accelerations of iteration ``k``: measured (with its noise draw) and clean."""
    data = plant.simulate(drive, dt)
    measured = noisy(data, snr_db, seed, iteration_stream(k))
    return np.asarray(measured.y, dtype=float), np.asarray(data.y, dtype=float)


def _crosstalk(plant: Plant, drive: np.ndarray, target: np.ndarray, dt: float) -> np.ndarray:
    ny, nu = target.shape[1], drive.shape[1]
    out = np.full((ny, nu), np.nan)
    if nu < 2:
        return out
    rms = np.sqrt(np.mean(target**2, axis=0))
    for j in range(nu):
        alone = np.zeros_like(drive)
        alone[:, j] = drive[:, j]
        try:
            y = np.asarray(plant.simulate(alone, dt).y, dtype=float)
        except PlantLimitError:
            continue
        with np.errstate(divide="ignore"):
            level = 20 * np.log10(np.sqrt(np.mean(y**2, axis=0)) / rms)
        for i in range(ny):
            if i != j:
                out[i, j] = level[i]
    return out


def _check(
    target: np.ndarray, dt: float, gain: float, iterations: int, tolerance_db: float,
    regularisation: float,
) -> np.ndarray:  # fmt: skip
    t = np.asarray(target, dtype=float)
    if t.ndim != 2 or t.shape[0] < 16:
        raise ValueError(f"replicate: target must be (N, ny) with N >= 16; got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ValueError("replicate: the target has NaN or infinite samples")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"replicate: dt must be positive (s); got {dt!r}")
    if not 0 < gain <= 1:
        raise ValueError(f"replicate: gain must lie in (0, 1]; got {gain!r}")
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
        raise ValueError(f"replicate: iterations must be an integer >= 0; got {iterations!r}")
    if not _finite_number(tolerance_db):
        raise ValueError(
            f"replicate: tolerance_db must be a finite number of dB (the error to stop at); got "
            f"{tolerance_db!r}"
        )
    if not (_finite_number(regularisation) and regularisation >= 0):
        raise ValueError(
            f"replicate: regularisation must be a finite number >= 0; got {regularisation!r}"
        )
    return t


def _finite_number(value: object) -> bool:
    """A real number (not a bool) that is finite."""
    return (
        isinstance(value, (int, float, np.integer, np.floating))
        and not isinstance(value, bool)
        and bool(np.isfinite(value))
    )


def replicate(
    plant: Plant,
    target: np.ndarray,
    dt: float,
    model: ModelResponse,
    *,
    iterations: int = 5,
    gain: float = 1.0,
    regularisation: float = REGULARISATION,
    tolerance_db: float = -30.0,
    snr_db: float | None = None,
    seed: int = 0,
    stop_early: bool = True,
    stop_on_growth: bool = True,
    limits: bool = True,
    **unknown: Any,
) -> ReplicationResult:
    """Iterate the drives of ``plant`` so that it replicates ``target`` (module docstring).

    Parameters
    ----------
    plant : Plant
        The table(s): ``plant.simulate(drive, dt).y`` are the accelerations.
    target : ndarray (N, ny)
        Target accelerations of every table, in the plant's output units; ``dt`` (s) apart.
    dt : float
        Sample interval, s.
    model : ModelResponse
        The identified Ĥ (ny × nu) whose regularised inverse corrects the drives.
    iterations, gain : int, float
        Corrections after the first drive (the inverse of the target); α in (0, 1],
        the share of each correction applied.
    regularisation, tolerance_db : float
        ε of the regularised inverse; stop when every table's measured error is at most
        ``tolerance_db`` (dB rel).
    snr_db, seed : float or None, int
        Sensor noise on the measured accelerations (a fresh draw per iteration from
        ``seed``); None: noise-free.
    stop_early, stop_on_growth : bool
        Stop at the tolerance, or when the error no longer falls — with
        ``stop_on_growth``, also after :data:`GROWTH_STOP` iterations without a fall
        (module docstring); False runs every iteration (divergence shows). A refused
        drive stops it either way.
    limits : bool
        Run the plant within its limits (:meth:`~sysid.plant.Plant.with_limits`: a
        drive past a table's stroke, velocity or valve is refused).
    **unknown
        Not accepted: any other keyword is a ``TypeError``.

    Returns
    -------
    ReplicationResult
        The iterations, why they stopped, and the cross-talk of the last drive.

    Raises
    ------
    ValueError
        An invalid target, dt, gain, iterations, tolerance or regularisation; a model
        whose outputs are not the target's tables; a first drive the plant refuses.
    """
    if unknown:
        raise TypeError(f"replicate() got unexpected keyword arguments {sorted(unknown)}")
    t = _check(target, dt, gain, iterations, tolerance_db, regularisation)
    plant = plant.with_limits() if limits else plant
    correction = _corrector(model, t, dt, regularisation)
    done, reason = _iterate(
        plant, t, dt, correction, iterations=iterations, gain=gain, tolerance_db=tolerance_db,
        snr_db=snr_db, seed=seed, stop_early=stop_early, stop_on_growth=stop_on_growth,
    )  # fmt: skip
    if not done:
        raise ValueError(f"replicate: {reason}")
    last = done[-1]
    ny = t.shape[1]
    return ReplicationResult(
        model=model.name, target=t, dt=dt, iterations=tuple(done), stop_reason=reason,
        converged=bool(np.all(last.scores.rms_db <= tolerance_db)), tolerance_db=tolerance_db,
        gain=gain, regularisation=regularisation, snr_db=snr_db,
        crosstalk_db=_crosstalk(plant, last.drive, t, dt),
        table_names=tuple(plant.output_names[:ny]),
    )  # fmt: skip


def _corrector(
    model: ModelResponse, target: np.ndarray, dt: float, regularisation: float
) -> Callable[[np.ndarray], np.ndarray]:
    """The drive correction of an error (N, ny): the error filtered by the regularised inverse
    of the model, zero-padded to twice its length so that the filter does not wrap around."""
    n, ny = target.shape
    if model.G.shape[1] != ny:
        raise ValueError(
            f"replicate: the model {model.name!r} has {model.G.shape[1]} outputs; "
            f"the target has {ny} tables"
        )
    m = 2 * n
    inverse = regularised_inverse(model.at(np.fft.rfftfreq(m, dt)), regularisation)

    def correction(error: np.ndarray) -> np.ndarray:
        spectrum = np.fft.rfft(error, n=m, axis=0)
        return np.fft.irfft(np.einsum("fij,fj->fi", inverse, spectrum), n=m, axis=0)[:n]

    return correction


def _iterate(
    plant: Plant,
    t: np.ndarray,
    dt: float,
    correction: Callable[[np.ndarray], np.ndarray],
    *,
    iterations: int,
    gain: float,
    tolerance_db: float,
    snr_db: float | None,
    seed: int,
    stop_early: bool,
    stop_on_growth: bool,
) -> tuple[list[Iteration], str]:
    """The iterations :func:`replicate` runs on the target ``t``, and why they stopped: the
    first drive is the correction of the target itself, each later one adds ``gain`` times
    the correction of the last measured error."""
    done: list[Iteration] = []
    drive, step = correction(t), None
    sa_t = _spectra(t, dt)
    reason, growth = f"reached {iterations} iterations", 0
    for k in range(iterations + 1):
        try:
            drive, measured, clean = _admitted(plant, drive, done, step, gain, dt, snr_db,
                                               seed, k)  # fmt: skip
        except PlantLimitError as exc:
            reason = f"the plant refused the drive of iteration {k}: {exc}"
            break
        scores = _metrics(measured, t, dt, sa_t)
        it = Iteration(k, drive, measured, clean, scores, _metrics(clean, t, dt, sa_t))
        worst = float(np.max(it.scores.rms_db))
        growth = growth + 1 if done and not worst < float(np.max(done[-1].scores.rms_db)) else 0
        done.append(it)
        if stop_early and worst <= tolerance_db:
            reason = f"every table within {tolerance_db:g} dB at iteration {k}"
            break
        if stop_early and stop_on_growth and growth >= GROWTH_STOP:
            reason = f"the error did not fall in {GROWTH_STOP} iterations in a row (to {k})"
            break
        if k < iterations:
            step = correction(t - measured)
            drive = drive + gain * step
    return done, reason


def _admitted(
    plant: Plant,
    drive: np.ndarray,
    done: Sequence[Iteration],
    step: np.ndarray | None,
    gain: float,
    dt: float,
    snr_db: float | None,
    seed: int,
    k: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The drive of iteration ``k`` the plant admits, and what it measured with it.

    A correction ``step`` the plant refuses (:class:`~sysid.exceptions.PlantLimitError`:
    a table would pass its stroke, velocity or valve limit) is applied again at
    half the gain, up to :data:`BACKOFF` times; the first drive (iteration 0)
    has no earlier one to fall back on, so its refusal stands.
    """
    tries = 0
    while True:
        try:
            measured, clean = _measure(plant, drive, dt, snr_db, seed, k)
            return drive, measured, clean
        except PlantLimitError:
            if not done or step is None or tries == BACKOFF:
                raise
            tries += 1
            drive = done[-1].drive + gain * 0.5**tries * step


def replication_plot(results: Sequence[ReplicationResult], title: str = "") -> Figure:
    """Measured RMS error (dB) against iteration, a line per result and table.

    Parameters
    ----------
    results : sequence of ReplicationResult
        The iterations to draw, a colour per result.
    title : str, optional
        The axes' title; default "Drive-signal iteration".

    Returns
    -------
    matplotlib.figure.Figure
        The figure (nothing is shown or saved).
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), layout="constrained")
    ax = fig.subplots()
    styles = ("-", "--", ":", "-.")
    for k, result in enumerate(results):
        errors = result.errors_db
        names = result.table_names or tuple(f"table {i + 1}" for i in range(errors.shape[1]))
        index = [it.index for it in result.iterations]
        for i, name in enumerate(names):
            ax.plot(index, errors[:, i], styles[i % len(styles)], marker="o", color=f"C{k}",
                    label=f"{result.model}: {name}")  # fmt: skip
    if results:
        ax.axhline(results[0].tolerance_db, color="0.5", lw=0.8, ls=":", label="tolerance")
    ax.set_xlabel("iteration (0: the model's inverse of the target)")
    ax.set_ylabel("replication error, measured [dB rel target]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(title or "Drive-signal iteration")
    return fig
