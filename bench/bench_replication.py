"""Benchmark: drive-signal iteration (``sysid.replication.replicate``) against a textbook loop.

The task: make each table replicate El Centro's two horizontal components
(40 s at dt = 0.01 s) with the measured FRF of a 120 s white-noise run over
0.1-25 Hz at 40 dB SNR, five corrections at gain 1 with 40 dB sensor noise,
each table run within its stroke, velocity and valve limits. Ours:
``replicate`` (regularised inverse where the measured coherence holds,
zero-padded correction, every metric of every iteration against measured and
clean accelerations, cross-talk of the last drive). The peer, in the same
run: the textbook loop — the plain inverse per frequency, circular FFT, the
same plant simulations within the same limits, the RMS error only. Ours
costs more per iteration (it scores every iteration twice, with response
spectra, and simulates the cross-talk of the last drive); the textbook loop,
without a regularised inverse, inverts the estimate where it is noise too
(above the white noise's band, where the coherence is low) and its error
grows instead of falling. The paper study
runs one such iteration per run (its cost is inside the main job's time,
``bench_reproduce.py``).

Run: ``python bench/bench_replication.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import functools
import time
import warnings

import common  # puts the repository on sys.path
import numpy as np


def _textbook(plant, target, dt, G, iterations, snr_db, seed):
    """d ← d + H⁻¹ (t − a) with the plain inverse and circular FFTs; the RMS errors (dB)."""
    from sysid.noise import add_measurement_noise

    n = len(target)
    f = np.fft.rfftfreq(n, dt)
    H = np.stack([[np.interp(f, G.freqs, np.nan_to_num(G.G[:, i, j].real))
                   + 1j * np.interp(f, G.freqs, np.nan_to_num(G.G[:, i, j].imag))
                   for j in range(2)] for i in range(2)]).transpose(2, 0, 1)  # fmt: skip
    inv = np.linalg.pinv(H)
    rng = np.random.default_rng(seed)
    drive = np.fft.irfft(np.einsum("fij,fj->fi", inv, np.fft.rfft(target, axis=0)), n=n, axis=0)
    errors = []
    for _ in range(iterations + 1):
        y = plant.simulate(drive, dt).y
        y = add_measurement_noise(y, snr_db, rng)
        e = target - y
        errors.append(20 * np.log10(np.sqrt(np.mean(e**2, 0) / np.mean(target**2, 0))))
        drive = drive + np.fft.irfft(
            np.einsum("fij,fj->fi", inv, np.fft.rfft(e, axis=0)), n=n, axis=0
        )
    return np.array(errors)


def _one(kind: str, target: np.ndarray, dt: float) -> str:
    """The table row of one plant: both timed, both errors."""
    from sysid import registry
    from sysid.exceptions import PlantLimitError
    from sysid.experiments import identification_experiment
    from sysid.frequency import frequency_response_estimate
    from sysid.replication import ModelResponse, replicate

    plant = registry.create_plant(kind)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ident = identification_experiment(plant, "noise", dt=dt, duration=120.0, snr_db=40.0,
                                          seed=1, band=(0.1, 25.0))  # fmt: skip
        model = ModelResponse.from_estimate(frequency_response_estimate(ident))
        ours = functools.partial(replicate, plant, target, dt, model, iterations=5, snr_db=40.0,
                                 tolerance_db=-30.0, stop_early=False)  # fmt: skip
        peer = functools.partial(_textbook, plant.with_limits(), target, dt, model, 5, 40.0, 0)
        ours()  # compile the plant's kernel
        t_ours = common.best_time(ours, repeats=3)
        result = ours()
        try:
            t_peer = common.best_time(peer, repeats=3)
            e = peer()[-1]
            peer_text, peer_time = f"{e[0]:.1f} / {e[1]:.1f} dB", f"{t_peer * 1e3:.0f} ms"
        except PlantLimitError as exc:  # the plain inverse drives a table past its limits
            peer_text, peer_time = f"refused: {str(exc).split(';')[0]}", "—"
    err = result.errors_db[-1]
    return (
        f"| {kind} | {t_ours * 1e3:.0f} ms | {peer_time} | "
        f"{err[0]:.1f} / {err[1]:.1f} dB ({result.outcome}) | {peer_text} |"
    )


def main() -> None:
    from sysid.experiments import DatasetConfig, wave_references

    dt = 0.01
    target, _ = wave_references("elcentro", DatasetConfig(mode="components", duration=40.0))
    rows = [_one(kind, target, dt) for kind in ("linear", "realistic", "nonlinear")]
    body = f"""
Script: `bench/bench_replication.py`. Machine: {common.machine()}.

{__doc__.split("Run:")[0].split(chr(10), 2)[2].strip()}

Best of 3, one process. Error: measured, after the fifth correction (every one run), table 1 /
table 2, and the outcome at a tolerance of -30 dB.

| plant | `replicate` | textbook loop | error, ours | error, textbook |
|---|---|---|---|---|
{chr(10).join(rows)}
"""
    print(body)
    path = common.write_section("replication", "Drive-signal iteration vs a textbook loop", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"{time.perf_counter() - t0:.0f} s")
