"""Benchmark: RLS and the fast Kalman tracker against padasip and filterpy.

N = 2e5 samples, 2 inputs, 2 outputs, na = nb = 4 (16 regressor columns, one
covariance shared by both outputs). Targets: RLS and the fast Kalman tracker
each at least 2 M samples/s, and at least 20x padasip's ``FilterRLS`` and
filterpy's ``KalmanFilter``.

Ours is timed whole (``fit``: regressor, recursion, innovations). The peers
run the same recursion in Python and are timed on the first 2e4 rows of the
same regressor (padasip: one filter per output; filterpy: the stacked state
of both outputs, as the toolkit's ``engine="filterpy"`` does); their rate per
sample is what is compared (they are linear in N). The estimates are
checked against each other on those rows.

Run: ``python bench/bench_recursive.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import time

import common  # puts the repository on sys.path
import numpy as np
import padasip
from filterpy.kalman import KalmanFilter

from estimators import RLS, KalmanTracker
from plants import coupled_pair

N = 200_000
N_PEER = 20_000


def main() -> None:
    system = coupled_pair()
    u = np.random.default_rng(7).standard_normal((N, 2))
    data = system.simulate(u, noise_std=0.01, seed=3)
    rls = RLS(na=4, nb=4, nk=1, lam=0.999, delta=1e-3)
    kf = KalmanTracker(na=4, nb=4, nk=1, q=1e-8, r=1e-4, p0=1e3)
    t_rls = common.best_time(lambda: rls.fit(data), repeats=5)
    t_kf = common.best_time(lambda: kf.fit(data), repeats=5)
    phi, Y = rls.structure_.regressor(data)
    phi, Y = phi[:N_PEER], Y[:N_PEER]

    t0 = time.perf_counter()
    weights = []
    for i in range(2):
        f = padasip.filters.FilterRLS(phi.shape[1], mu=0.999, eps=1e-3, w="zeros")
        f.run(Y[:, i], phi)
        weights.append(f.w)
    t_pa = (time.perf_counter() - t0) / N_PEER
    ours = RLS(na=4, nb=4, nk=1, lam=0.999, delta=1e-3).fit(data[: N_PEER + 4])
    np.testing.assert_allclose(ours.theta_, np.column_stack(weights), atol=1e-8)

    d = phi.shape[1]
    t0 = time.perf_counter()
    kfp = KalmanFilter(dim_x=2 * d, dim_z=2)
    kfp.x = np.zeros((2 * d, 1))
    kfp.P = np.eye(2 * d) * 1e3
    kfp.F = np.eye(2 * d)
    kfp.Q = np.eye(2 * d) * 1e-8
    kfp.R = np.eye(2) * 1e-4
    H = np.zeros((2, 2 * d))
    for k in range(N_PEER):
        H[0, :d] = phi[k]
        H[1, d:] = phi[k]
        kfp.H = H
        kfp.predict()
        kfp.update(Y[k].reshape(-1, 1))
    t_fp = (time.perf_counter() - t0) / N_PEER
    ours_kf = KalmanTracker(na=4, nb=4, nk=1, q=1e-8, r=1e-4, p0=1e3).fit(data[: N_PEER + 4])
    np.testing.assert_allclose(ours_kf.theta_, kfp.x[:, 0].reshape(2, d).T, atol=1e-8)

    r_rls, r_kf = N / t_rls, N / t_kf
    r_pa, r_fp = 1 / t_pa, 1 / t_fp
    rows = "\n".join(
        [
            f"| `RLS` (λ = 0.999) | {r_rls / 1e6:.2f} | padasip `FilterRLS`, one per output "
            f"| {r_pa / 1e3:.1f} | {r_rls / r_pa:.0f}x |",
            f"| `KalmanTracker` (fast engine) | {r_kf / 1e6:.2f} | filterpy `KalmanFilter`, "
            f"stacked state | {r_fp / 1e3:.1f} | {r_kf / r_fp:.0f}x |",
        ]
    )
    ok = r_rls >= 2e6 and r_kf >= 2e6 and r_rls / r_pa >= 20 and r_kf / r_fp >= 20
    body = f"""
Script: `bench/bench_recursive.py`. Machine: {common.machine()}.

N = 2e5, 2 inputs, 2 outputs, na = nb = 4 (16 regressor columns, 32 parameters,
one 16 x 16 covariance shared by both outputs; RLS runs in square-root (Potter)
form, the tracker with q > 0 in covariance form). Ours: `fit` whole — regressor,
recursion, innovations and the excitation check of every fit — best of 5.
Peers: Python loops, timed on the first 2e4 rows (rate per sample compared),
estimates checked equal to ours to 1e-8.

| estimator | rate [M samples/s] | peer | peer rate [k samples/s] | speed-up |
|---|---|---|---|---|
{rows}

Targets (>= 2 M samples/s each and >= 20x the peers): {"met" if ok else "NOT MET"}.
"""
    print(body)
    path = common.write_section(
        "recursive", "RLS and Kalman tracking vs padasip and filterpy", body
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
