"""Benchmark: least-squares ARX fitting against statsmodels OLS.

N = 2e3, 2e4, 2e5 samples, 2 inputs, 2 outputs, na = nb = 4, nk = 1.
``ARX.fit`` is timed whole: regressor construction, the guarded Cholesky solve,
residuals, the statistics object and the checks every fit runs (excitation of
the inputs, stability of the model). statsmodels is given the regressor
already built (its construction is not counted against it) and fits OLS for
each of the two outputs. Target: >= 4 M samples/s at N = 2e5 and >= 5x statsmodels.

Run: ``python bench/bench_arx.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import common
import numpy as np
import statsmodels.api as sm

from estimators import ARX
from plants import coupled_pair


def main() -> None:
    system = coupled_pair()
    rows = []
    for n in (2_000, 20_000, 200_000):
        u = np.random.default_rng(n).standard_normal((n, 2))
        data = system.simulate(u, noise_std=0.01, seed=1)
        model = ARX(na=4, nb=4, nk=1)
        t_arx = common.best_time(lambda m=model, d=data: m.fit(d))
        phi, Y = model.structure_.regressor(data)
        t_sm = common.best_time(lambda Y=Y, X=phi: [sm.OLS(Y[:, i], X).fit() for i in range(2)])
        np.testing.assert_allclose(
            model.theta_[:, 0], sm.OLS(Y[:, 0], phi).fit().params, rtol=0, atol=1e-9
        )
        rows.append((n, t_arx, n / t_arx / 1e6, t_sm, n / t_sm / 1e6, t_sm / t_arx))
        print(
            f"N={n:>7}: ARX {t_arx * 1e3:8.2f} ms ({n / t_arx / 1e6:6.2f} M samples/s), "
            f"statsmodels {t_sm * 1e3:8.2f} ms, speed-up {t_sm / t_arx:5.1f}x"
        )
    n, t_arx, rate, t_sm, _, ratio = rows[-1]
    verdict = (
        f"At N = 2e5: **{rate:.1f} M samples/s** (target >= 4) and **{ratio:.1f}x** statsmodels "
        f"(target >= 5): {'both met' if rate >= 4 and ratio >= 5 else 'NOT MET'}."
    )
    table = "\n".join(
        f"| {n:,} | {ta * 1e3:.2f} | {ra:.2f} | {ts * 1e3:.2f} | {rs:.2f} | {x:.1f}x |"
        for n, ta, ra, ts, rs, x in rows
    )
    body = f"""
Script: `bench/bench_arx.py`. Machine: {common.machine()}.

2 inputs, 2 outputs, na = nb = 4, nk = 1 (16 regressor columns, 32 parameters).
`ARX.fit` is timed whole (regressor, guarded Cholesky solve, residuals,
statistics, the excitation and stability checks); statsmodels `OLS(...).fit()`
gets the regressor ready-made and is run once per output.

| N | ARX fit [ms] | ARX [M samples/s] | statsmodels [ms] | statsmodels [M samples/s] | speed-up |
|---|---|---|---|---|---|
{table}

{verdict}
"""
    path = common.write_section("arx", "ARX fitting vs statsmodels OLS", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
