"""The measured frequency response: nonparametric MIMO FRF estimates with coherence and bounds.

From input-output data, Welch's method (averaged, windowed, overlapping
segments) estimates the spectral matrices ``S_uu`` (nu × nu), ``S_yu``
(ny × nu) and ``S_yy`` per frequency, and from them the frequency response
of the system ``y = G u + v`` (Bendat & Piersol, *Random Data*, 4th ed.,
Ch. 7 and 9; Pintelon & Schoukens, *System Identification: A Frequency
Domain Approach*, Ch. 2):

* **H1** ``Ĝ = S_yu S_uu⁻¹`` — unbiased under output noise (the usual
  choice; the input spectral matrix is inverted, so two inputs are
  separated when they are not copies of each other);
* **H2** ``Ĝ = S_yy S_uy⁻¹`` (square systems) — unbiased under input noise.

With it come, per frequency:

* the **ordinary coherence** of every path ``|S_yu,ij|² / (S_yy,ii S_uu,jj)``
  and the **multiple coherence** of every output, ``1 - S_vv,ii / S_yy,ii``
  with the residual spectrum ``S_vv = S_yy - S_yu S_uu⁻¹ S_uy``: the share of
  the output the inputs explain linearly;
* a **confidence circle** around each ``Ĝ_ij`` (Goodman 1965; Bendat &
  Piersol Eq. 9.90): ``|Ĝ_ij - G_ij|² ≤ F_{2, 2(n_d - q)}(level) ·
  S_vv,ii [S_uu⁻¹]_jj / (n_d - q)`` with q inputs and ``n_d`` the equivalent
  number of independent averages of the overlapping windows (Welch 1967);
* the **input spectral matrix's condition**: where one input is (nearly) a
  linear filter of the others — inputs that are delayed copies of each other, whose
  input coherence is above 0.99 — ``S_uu`` is singular, the paths cannot be
  separated, and the estimate says so (an
  :class:`~sysid.exceptions.IdentifiabilityWarning`) and is NaN there; it is
  NaN too where an input has (almost) no power — outside a band-limited
  input's band.

Computing (:func:`frequency_response_estimate`) is apart from plotting
(:func:`frequency_response_plot`).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sysid.data import IOData, as_experiments
from sysid.exceptions import IdentifiabilityWarning

__all__ = [
    "METHODS",
    "FrequencyResponseEstimate",
    "frequency_response_estimate",
    "frequency_response_plot",
]

#: The estimators of :func:`frequency_response_estimate`.
METHODS = ("H1", "H2")


@dataclass(frozen=True)
class FrequencyResponseEstimate:
    """A nonparametric frequency response estimate (module docstring for each quantity).

    Parameters
    ----------
    freqs : ndarray (F,)
        Frequencies, Hz (0 to Nyquist).
    G : ndarray (F, ny, nu), complex
        The estimate; NaN where the input spectral matrix is singular.
    coherence : ndarray (F, ny, nu)
        Ordinary coherence of each path.
    multiple_coherence : ndarray (F, ny)
        Share of each output's power explained linearly by all inputs.
    radius : ndarray (F, ny, nu)
        Radius of the ``level`` confidence circle around each ``G_ij``.
    input_coherence : ndarray (F,)
        The largest multiple coherence of one input with the others (0 for
        one input): 1 means a copy.
    singular : ndarray (F,) of bool
        Where ``S_uu`` counts as singular (``input_coherence`` above the threshold).
    excited : ndarray (F,) of bool
        Where every input has power (at least ``min_input_power`` of its
        peak); G is NaN elsewhere — there is nothing to estimate from.
    method, window : str
        The estimator (``"H1"`` or ``"H2"``) and the Welch window's name.
    nperseg, n_segments : int
        Segment length (samples) and number of segments averaged.
    n_averages : float
        Equivalent number of independent averages ``n_d`` of the overlapping windows.
    level : float
        Confidence level of ``radius``.
    dt : float
        Sample interval of the data, s.
    input_names, output_names : tuple of str
        The data's channel names.
    """

    freqs: np.ndarray
    G: np.ndarray
    coherence: np.ndarray
    multiple_coherence: np.ndarray
    radius: np.ndarray
    input_coherence: np.ndarray
    singular: np.ndarray
    excited: np.ndarray
    method: str
    window: str
    nperseg: int
    n_segments: int
    n_averages: float
    level: float
    dt: float
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]

    def magnitude_db(self) -> np.ndarray:
        """``20 log10 |Ĝ|`` (F, ny, nu).

        Returns
        -------
        ndarray, shape (F, ny, nu)
            Magnitude of the estimate, dB (NaN where G is NaN).
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            return 20 * np.log10(np.abs(self.G))

    def magnitude_bounds_db(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper ``level`` bounds of ``|G|``, dB (-inf where the circle holds 0).

        Returns
        -------
        lower : ndarray, shape (F, ny, nu)
            ``20 log10(|G| - radius)``, dB.
        upper : ndarray, shape (F, ny, nu)
            ``20 log10(|G| + radius)``, dB.
        """
        mag = np.abs(self.G)
        with np.errstate(divide="ignore", invalid="ignore"):
            lower = 20 * np.log10(np.where(mag > self.radius, mag - self.radius, 0.0))
            upper = 20 * np.log10(mag + self.radius)
        return lower, upper

    def band(self, low: float, high: float) -> np.ndarray:
        """Boolean mask of the frequencies in ``[low, high]`` Hz.

        Parameters
        ----------
        low, high : float
            Band edges, Hz, both included.

        Returns
        -------
        ndarray of bool, shape (F,)
            True at the frequencies inside the band.
        """
        return (self.freqs >= low) & (self.freqs <= high)


def _equivalent_averages(window: np.ndarray, step: int, n_segments: int) -> float:
    """Welch's equivalent number of independent averages for overlapping windows.

    ``n_d = K / (1 + 2 Σ_{l=1}^{K-1} (1 - l/K) ρ(l)²)``, with ρ(l) the
    normalised overlap of the window with itself shifted by l steps.
    """
    w2 = float(np.sum(window**2))
    total = 0.0
    for lag in range(1, n_segments):
        shift = lag * step
        if shift >= window.size:
            break
        rho = float(np.sum(window[: window.size - shift] * window[shift:])) / w2
        total += (1.0 - lag / n_segments) * rho**2
    return n_segments / (1.0 + 2.0 * total)


def _segments(x: np.ndarray, nperseg: int, step: int) -> np.ndarray:
    """Overlapping segments (K, nperseg, channels) of x (N, channels), mean removed."""
    view = np.lib.stride_tricks.sliding_window_view(x, nperseg, axis=0)[::step]
    seg = np.moveaxis(view, -1, 1)
    return seg - seg.mean(axis=1, keepdims=True)


def frequency_response_estimate(
    data: IOData | Sequence[IOData],
    *,
    nperseg: int | None = None,
    window: str = "hann",
    overlap: float = 0.5,
    method: str = "H1",
    level: float = 0.95,
    max_input_coherence: float = 0.98,
    min_input_power: float = 1e-6,
) -> FrequencyResponseEstimate:
    """The MIMO frequency response of ``data`` by Welch-averaged H1 or H2 (module docstring).

    Parameters
    ----------
    data : IOData or sequence of IOData
        One or several experiments (their segments are averaged together);
        they must agree in channels and dt.
    nperseg : int, optional
        Segment length, samples (default: the largest power of two not above
        a quarter of the shortest experiment, at most 1024). The frequency
        resolution is ``1 / (nperseg · dt)``.
    window : str
        A :func:`scipy.signal.get_window` name.
    overlap : float
        Fraction of a segment shared with the next, in [0, 1).
    method : {"H1", "H2"}
        H2 needs as many outputs as inputs.
    level : float
        Confidence level of :attr:`FrequencyResponseEstimate.radius`.
    max_input_coherence : float
        Where an input's multiple coherence with the others exceeds this, the
        input spectral matrix counts as singular: G is NaN there and an
        :class:`~sysid.exceptions.IdentifiabilityWarning` names the share of
        the band.
    min_input_power : float
        Frequencies where an input's power is below this fraction of its
        peak (outside a band-limited input's band) are not excited: G is NaN
        there (``excited``).

    Returns
    -------
    FrequencyResponseEstimate
    """
    experiments = as_experiments(data)
    first = experiments[0]
    nperseg = _checked_options(
        experiments, nperseg, overlap, method, level, max_input_coherence, min_input_power
    )
    spectra = _welch_spectra(experiments, nperseg, window, overlap)
    freqs = np.fft.rfftfreq(nperseg, first.dt)
    d_u, input_coh, singular, excited = _input_condition(
        spectra.Suu, max_input_coherence, min_input_power
    )
    usable = ~singular & excited
    G, Suu_inv = _response(spectra, usable, method)
    coherence, multiple, radius = _coherence_and_radius(spectra, Suu_inv, d_u, level)
    singular &= excited  # where nothing is excited, the inputs' relation is not measured
    if singular.any():
        _warn_singular(singular, freqs.size, input_coh, max_input_coherence)
    return FrequencyResponseEstimate(
        freqs=freqs,
        G=G,
        coherence=np.clip(np.nan_to_num(coherence, nan=0.0), 0.0, 1.0),
        multiple_coherence=np.clip(np.nan_to_num(multiple, nan=0.0), 0.0, 1.0),
        radius=radius,
        input_coherence=np.clip(input_coh, 0.0, 1.0),
        singular=singular,
        excited=excited,
        method=method,
        window=window,
        nperseg=nperseg,
        n_segments=spectra.n_segments,
        n_averages=float(spectra.n_averages),
        level=float(level),
        dt=first.dt,
        input_names=first.input_names,
        output_names=first.output_names,
    )


def _checked_options(
    experiments: Sequence[IOData],
    nperseg: int | None,
    overlap: float,
    method: str,
    level: float,
    max_input_coherence: float,
    min_input_power: float,
) -> int:
    """The segment length (default: the largest power of two not above a quarter of the
    shortest experiment, at most 1024), once the experiments agree and every option of
    :func:`frequency_response_estimate` is valid."""
    first = experiments[0]
    for k, e in enumerate(experiments[1:], start=1):
        if (e.n_inputs, e.n_outputs, e.dt) != (first.n_inputs, first.n_outputs, first.dt):
            raise ValueError(
                f"frequency_response_estimate: experiment {k} has {e.n_inputs} inputs, "
                f"{e.n_outputs} outputs and dt = {e.dt} s; experiment 0 has {first.n_inputs}, "
                f"{first.n_outputs} and {first.dt} s"
            )
    if method not in METHODS:
        raise ValueError(f"method must be one of {list(METHODS)}; got {method!r}")
    nu, ny = first.n_inputs, first.n_outputs
    if method == "H2" and nu != ny:
        raise ValueError(f"method='H2' needs as many outputs as inputs; got {ny} and {nu}")
    shortest = min(e.n_samples for e in experiments)
    if nperseg is None:
        nperseg = int(min(1024, 2 ** int(np.floor(np.log2(max(2, shortest // 4))))))
    if isinstance(nperseg, bool) or not isinstance(nperseg, (int, np.integer)) or nperseg < 4:
        raise ValueError(f"nperseg must be an integer >= 4; got {nperseg!r}")
    if nperseg > shortest:
        raise ValueError(
            f"nperseg = {nperseg} is longer than the shortest experiment ({shortest} samples)"
        )
    if not isinstance(overlap, (int, float)) or not 0.0 <= overlap < 1.0:
        raise ValueError(f"overlap must lie in [0, 1); got {overlap!r}")
    if not isinstance(level, (int, float)) or not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1); got {level!r}")
    if not 0.0 < max_input_coherence <= 1.0:
        raise ValueError(f"max_input_coherence must lie in (0, 1]; got {max_input_coherence!r}")
    if not 0.0 <= min_input_power < 1.0:
        raise ValueError(f"min_input_power must lie in [0, 1); got {min_input_power!r}")
    return int(nperseg)


@dataclass(frozen=True)
class _Spectra:
    """Welch's averaged spectral matrices per frequency and what they average."""

    Suu: np.ndarray  # (F, nu, nu)
    Syu: np.ndarray  # (F, ny, nu)
    Syy: np.ndarray  # (F, ny, ny)
    n_segments: int
    n_averages: float  # the equivalent number of independent averages


def _welch_spectra(
    experiments: Sequence[IOData], nperseg: int, window: str, overlap: float
) -> _Spectra:
    """The spectral matrices of the windowed, overlapping segments of every experiment,
    averaged together; refused when they average too few segments for the inputs."""
    import scipy.signal  # here: slow to import

    win = scipy.signal.get_window(window, nperseg)
    step = max(1, round(nperseg * (1.0 - overlap)))
    U_parts, Y_parts, n_avg = [], [], 0.0
    for e in experiments:
        u = _segments(np.asarray(e.u, dtype=np.float64), nperseg, step)
        y = _segments(np.asarray(e.y, dtype=np.float64), nperseg, step)
        U_parts.append(np.fft.rfft(u * win[None, :, None], axis=1))
        Y_parts.append(np.fft.rfft(y * win[None, :, None], axis=1))
        n_avg += _equivalent_averages(win, step, u.shape[0])
    U = np.concatenate(U_parts)  # (K, F, nu)
    Y = np.concatenate(Y_parts)  # (K, F, ny)
    K = U.shape[0]
    nu = experiments[0].n_inputs
    if n_avg <= nu:
        raise ValueError(
            f"frequency_response_estimate: {K} segments ({n_avg:.1f} equivalent averages) for "
            f"{nu} inputs; need more than {nu}: use a shorter nperseg or more data"
        )
    return _Spectra(
        Suu=np.einsum("kfi,kfj->fij", U, U.conj()) / K,
        Syu=np.einsum("kfi,kfj->fij", Y, U.conj()) / K,
        Syy=np.einsum("kfi,kfj->fij", Y, Y.conj()) / K,
        n_segments=K,
        n_averages=n_avg,
    )


def _input_condition(
    Suu: np.ndarray, max_input_coherence: float, min_input_power: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """How far ``S_uu`` is from singular, per frequency: the inputs' powers, the largest
    multiple coherence of one input with the others, where that makes ``S_uu`` singular, and
    where every input is excited."""
    nu = Suu.shape[1]
    d_u = np.real(np.einsum("fii->fi", Suu))
    with np.errstate(divide="ignore", invalid="ignore"):
        norm = Suu / np.sqrt(d_u[:, :, None] * d_u[:, None, :])
        if nu > 1:
            inv_norm = np.linalg.pinv(norm)
            input_coh = np.max(1.0 - 1.0 / np.real(np.einsum("fii->fi", inv_norm)), axis=1)
        else:
            input_coh = np.zeros(Suu.shape[0])
    input_coh = np.where(np.isfinite(input_coh), input_coh, 1.0)
    singular = input_coh > max_input_coherence
    excited = np.all(d_u >= min_input_power * d_u.max(axis=0, keepdims=True), axis=1)
    excited &= np.all(d_u > 0, axis=1)
    return d_u, input_coh, singular, excited


def _response(spectra: _Spectra, usable: np.ndarray, method: str) -> tuple[np.ndarray, np.ndarray]:
    """The H1 or H2 estimate, NaN where ``usable`` is false, and the inverse of ``S_uu`` (NaN
    there too)."""
    Suu, Syu, Syy = spectra.Suu, spectra.Syu, spectra.Syy
    Suu_inv = np.full_like(Suu, np.nan)
    Suu_inv[usable] = np.linalg.inv(Suu[usable])
    if method == "H1":
        G = Syu @ Suu_inv
    else:
        G = np.full_like(Syu, np.nan)
        Suy = np.conj(np.swapaxes(Syu, 1, 2))
        G[usable] = Syy[usable] @ np.linalg.inv(Suy[usable])
    return G, Suu_inv


def _coherence_and_radius(
    spectra: _Spectra, Suu_inv: np.ndarray, d_u: np.ndarray, level: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ordinary coherence of every path, the multiple coherence of every output and the
    radius of every path's ``level`` confidence circle (before clipping to [0, 1])."""
    Syu, Syy = spectra.Syu, spectra.Syy
    nu = Suu_inv.shape[1]
    Svv = Syy - Syu @ Suu_inv @ np.conj(np.swapaxes(Syu, 1, 2))
    d_y = np.real(np.einsum("fii->fi", Syy))
    d_v = np.maximum(np.real(np.einsum("fii->fi", Svv)), 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        coherence = np.abs(Syu) ** 2 / (d_y[:, :, None] * d_u[:, None, :])
        multiple = 1.0 - d_v / d_y
        dof = spectra.n_averages - nu
        import scipy.stats

        fq = scipy.stats.f.ppf(level, 2, 2 * dof)
        radius = np.sqrt(
            fq * d_v[:, :, None] * np.real(np.einsum("fjj->fj", Suu_inv))[:, None, :] / dof
        )
    return coherence, multiple, radius


def _warn_singular(
    singular: np.ndarray, n_freqs: int, input_coh: np.ndarray, max_input_coherence: float
) -> None:
    """Warn, for the caller of :func:`frequency_response_estimate`, of the frequencies where
    the inputs cannot be told apart (their share of the band, 0 Hz left out)."""
    share = float(np.mean(singular[1:])) if n_freqs > 1 else 1.0
    warnings.warn(
        f"frequency_response_estimate: the input spectral matrix is singular at "
        f"{singular.sum()} of {n_freqs} frequencies ({share:.0%}; input coherence up to "
        f"{np.max(input_coh):.4f} > {max_input_coherence}): one input is a filtered copy of "
        "another (e.g. a delayed reference), so the paths cannot be separated there; the "
        "estimate is NaN at those frequencies",
        IdentifiabilityWarning,
        stacklevel=3,
    )


def frequency_response_plot(
    estimate: FrequencyResponseEstimate,
    models: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    *,
    band: tuple[float, float] | None = None,
    phase: bool = True,
    title: str | None = None,
) -> Any:
    """Magnitude (and phase) of every path of ``estimate`` with its confidence band.

    ``models`` maps a name to ``(freqs_hz, G)`` (G of shape (F, ny, nu)):
    identified or true responses drawn over the estimate. Returns a
    Matplotlib Figure (nothing is shown or saved).

    Parameters
    ----------
    estimate : FrequencyResponseEstimate
        The measured response, drawn as dots with its ``level`` bounds shaded.
    models : mapping of str to (ndarray, ndarray), optional
        Responses drawn as lines: name to ``(freqs_hz, G)``, frequencies in Hz and G
        of shape (F, ny, nu).
    band : tuple of (float, float), optional
        A frequency band (Hz) to shade on every axis.
    phase : bool, default True
        Draw a phase axis (degrees) under each magnitude axis (dB).
    title : str, optional
        The figure's title; default names the method, window and segments.

    Returns
    -------
    matplotlib.figure.Figure
        One column per input, a magnitude (and phase) row per output.
    """
    from matplotlib.figure import Figure

    ny, nu = len(estimate.output_names), len(estimate.input_names)
    rows = 2 * ny if phase else ny
    fig = Figure(figsize=(4.2 * nu, 2.4 * rows), layout="constrained")
    axes = np.asarray(fig.subplots(rows, nu, sharex=True, squeeze=False))
    f = estimate.freqs
    keep = f > 0
    lower, upper = estimate.magnitude_bounds_db()
    for i in range(ny):
        for j in range(nu):
            ax = axes[(2 * i if phase else i), j]
            ax.fill_between(f[keep], lower[keep, i, j], upper[keep, i, j], color="0.85", lw=0,
                            label=f"{estimate.level:.0%} bounds")  # fmt: skip
            ax.semilogx(f[keep], estimate.magnitude_db()[keep, i, j], ".", ms=2.5, color="k",
                        label=f"{estimate.method} estimate")  # fmt: skip
            for name, (fm, Gm) in (models or {}).items():
                ax.semilogx(fm, 20 * np.log10(np.maximum(np.abs(Gm[:, i, j]), 1e-12)), lw=1,
                            label=name)  # fmt: skip
            ax.set_title(f"G{i + 1}{j + 1}: {estimate.input_names[j]} → {estimate.output_names[i]}")
            ax.set_ylabel("magnitude [dB]")
            ax.grid(alpha=0.3, which="both")
            if band is not None:
                ax.axvspan(*band, color="tab:green", alpha=0.05)
            if phase:
                axp = axes[2 * i + 1, j]
                axp.semilogx(f[keep], np.degrees(np.angle(estimate.G[keep, i, j])), ".", ms=2.5,
                             color="k")  # fmt: skip
                for _name, (fm, Gm) in (models or {}).items():
                    axp.semilogx(fm, np.degrees(np.angle(Gm[:, i, j])), lw=1)
                axp.set_ylabel("phase [deg]")
                axp.set_ylim(-185, 185)
                axp.grid(alpha=0.3, which="both")
    for ax in axes[-1]:
        ax.set_xlabel("frequency [Hz]")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title or f"Measured frequency response ({estimate.method}, {estimate.window}, "
                 f"{estimate.n_segments} segments of {estimate.nperseg})")  # fmt: skip
    return fig
