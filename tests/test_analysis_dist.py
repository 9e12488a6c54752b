"""analysis._dist gives scipy.stats' values to the last bit, without importing scipy.stats."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy import stats

from analysis import _dist


def _same(a: float, b: float) -> bool:
    return (np.isnan(a) and np.isnan(b)) or np.float64(a).tobytes() == np.float64(b).tobytes()


@pytest.fixture(scope="module")
def rng() -> np.random.Generator:
    return np.random.default_rng(20261217)


def test_f_and_chi2_tails_equal_scipy_stats(rng):
    xs = np.concatenate([rng.gamma(1.0, 3.0, 300), rng.uniform(0, 1e-3, 20), [0.0, -1.0, np.inf, np.nan]])
    # integer df as the ANOVA has them, and the corrected fractional ones (eps * df)
    dfs = np.concatenate(
        [rng.integers(1, 80, 40).astype(float), rng.uniform(0.3, 80, 40), [0.0, -2.0, np.nan]]
    )
    for x in xs:
        d1, d2 = rng.choice(dfs, 2)
        assert _same(_dist.f_sf(x, d1, d2), stats.f.sf(x, d1, d2)), (x, d1, d2)
        assert _same(_dist.chi2_sf(x, d1), stats.chi2.sf(x, d1)), (x, d1)


def test_quantiles_and_the_normal_density_equal_scipy_stats(rng):
    for df in np.concatenate([np.arange(1, 200, 7.0), rng.uniform(0.5, 1e4, 30)]):
        for q in (1e-15, 1e-6, 0.05, 0.5, 0.95):
            assert _same(_dist.chi2_ppf(q, df), stats.chi2.ppf(q, df)), (q, df)
            assert _same(_dist.chi2_isf(q, df), stats.chi2.isf(q, df)), (q, df)
    for k in range(2, 60):
        q = 1e-17 / (k * (k - 1))
        assert _same(_dist.norm_isf(q), stats.norm.isf(q))
    z = np.concatenate([np.linspace(-8.5, 8.5, 288), rng.normal(0, 3, 1000)])
    assert np.array_equal(_dist.norm_pdf(z), stats.norm.pdf(z))


def test_the_tables_modules_do_not_import_scipy_stats():
    code = (
        "import sys, analysis.tables, analysis._ptukey, analysis.figures; "
        "print('scipy.stats' in sys.modules, 'matplotlib' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]
    code = (
        "import sys, analysis.tables; print('matplotlib' in sys.modules, 'scipy.interpolate' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]  # matplotlib for figures only; splines on first post hoc
