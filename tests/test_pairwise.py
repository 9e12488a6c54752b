"""The compiled pairwise summation (stylize/_pairwise.py) against numpy's own sums, to the bit."""

from __future__ import annotations

import numpy as np

from stylize._pairwise import PAIRWISE_MAX, pairwise_sum, pairwise_sums


def test_pairwise_sum_is_numpys_to_the_bit():
    rng = np.random.default_rng(17)
    lengths = [*range(0, 300), 383, 511, 512, 1000, 1029, 4096, PAIRWISE_MAX]
    for n in lengths:
        lo = int(rng.integers(0, 5))
        a = rng.normal(size=lo + n + 3) * 10.0 ** rng.uniform(-6, 6)
        assert pairwise_sum(a, lo, n) == np.add.reduce(a[lo : lo + n]), n
        x = a[lo : lo + n - n % 3].reshape(3, -1) if n >= 3 else a[None, lo : lo + n]
        rows = [pairwise_sum(np.ascontiguousarray(r), 0, r.size) for r in x]
        assert np.array_equal(rows, np.add.reduce(x, axis=1))  # numpy's row sums: pairwise per row


def test_pairwise_sums_are_numpys_sums():
    rng = np.random.default_rng(7)
    m = np.concatenate([np.arange(0, 300), rng.integers(300, PAIRWISE_MAX + 1, 60), [PAIRWISE_MAX]])
    flat = rng.normal(size=int(m.sum())) * 10 ** rng.uniform(-6, 6, int(m.sum()))
    first = np.cumsum(m) - m
    got = pairwise_sums(flat, first, m)
    want = np.array([flat[a : a + k].sum() for a, k in zip(first, m, strict=True)])
    np.testing.assert_array_equal(got, want)
