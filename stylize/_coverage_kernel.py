"""Compiled loops of :class:`stylize.coverage.Coverage`: which profiles can still match, and
the longest uncovered run.

:func:`hopeful` is, per profile of a round, whether any candidate span is within the
threshold and has an uncovered interior: ``within[k] and cs[ends[k]] == cs[starts[k]]``
(``cs`` counts the covered edges before each sample) for some ``k`` of the profile; it
stops at a profile's first eligible span.  :func:`longest_free_run` is
``Coverage.largest_gap`` in one scan.  ``tests/test_matchers_distance.py`` checks both
against their numpy forms (``test_coverage_finds_the_hopeful_profiles_as_the_numpy_form_did``).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray


@numba.njit(cache=True)
def hopeful(
    within: NDArray[np.bool_],
    starts: NDArray[np.int64],
    ends: NDArray[np.int64],
    cs: NDArray[np.int64],
    sizes: NDArray[np.int64],
) -> NDArray[np.bool_]:
    """Per profile (``sizes[i]`` consecutive candidates each): is any candidate eligible?"""
    out = np.zeros(sizes.size, dtype=np.bool_)
    k = 0
    for i in range(sizes.size):
        stop = k + sizes[i]
        while k < stop:
            if within[k] and cs[ends[k]] == cs[starts[k]]:
                out[i] = True
                break
            k += 1
        k = stop
    return out


@numba.njit(cache=True)
def longest_free_run(used: NDArray[np.int64]) -> int:
    """Length of the longest run of uncovered edges (``used == 0``), 0 if none."""
    best = run = 0
    for i in range(used.size):
        if used[i] == 0:
            run += 1
            if run > best:
                best = run
        else:
            run = 0
    return best
