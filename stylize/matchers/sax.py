"""Second approach: SAX, symbolic aggregate approximation (paper, "Second Approach"; Lin et al. 2003).

Both the query q (an example segment, stretched by each ScalingFactor) and
every window of the motion curve of the same length n (the sliding window
for unequal lengths) are z-normalised, reduced by PAA to ``w`` means and
mapped to symbols of an alphabet of ``a`` (3..10) letters through the
breakpoints that cut N(0, 1) into ``a`` equiprobable areas.  Words are
compared with the SAX lookup table ``dist(r, c) = 0 if |r - c| <= 1 else
beta_{max(r,c)-1} - beta_{min(r,c)}`` and

    MINDIST(Q', P') = sqrt(n / w) * sqrt(sum_i dist(q'_i, p'_i)^2)      (paper, eq. for min dist)

Threshold and ranking (the scale is per sample: distance / sqrt(n))
    MINDIST lower-bounds the Euclidean distance of the z-normalised curves,
    so a window whose ``MINDIST / sqrt(n)`` exceeds ``threshold`` cannot be
    within the threshold and its exact distance is never computed; that is
    where SAX saves work.  The rest get the exact z-normalised distance,
    which ranks them and must itself be within ``threshold`` (SAX words alone
    are too coarse to rank: words differing by at most one letter per cell
    all have MINDIST 0, and long segments of the wrong shape would be
    accepted first).  Equal distances go to the smaller MINDIST.

Ranking (``sax_rank``)
    ``"exact"`` (above) ranks by the exact distance; ``"mindist"`` ranks by
    MINDIST / sqrt(n), SAX's own approximation, and keeps the exact distance
    only as the threshold check (a window is a candidate where both are
    within ``threshold``) and to order equal MINDISTs: ``dist`` and
    ``tiebreak`` change places (:func:`_ranked`).

Keogh's scaling (``scaling="keogh"``, a :class:`~stylize.queries.KeoghQuery`)
    q_l and q_r are matched by these profiles (a part of fewer samples than
    ``paa`` with one PAA cell per sample), each start where q_l matches is
    paired with q_r's best placement (:mod:`stylize.matchers.keogh`), and the
    candidate's exact distance and MINDIST are those of the whole query with
    its middle stretched (``whole_sax`` of the Keogh kernel), ranked as
    ``sax_rank`` says.  SAX does not take the coverage's uncovered edges, so
    a candidate may cross a covered edge (the coverage then skips it).

Flat curves
    A window (or query) whose standard deviation is below ``FLAT`` times the
    channel's range is not normalised (its z-normalisation is all zeros),
    so that a hold matches a hold and not amplified tracker noise.

Computation
    :func:`profiles` runs one compiled pass per call
    (:mod:`stylize.matchers._sax_kernel`); :func:`profiles_numpy` is the
    numpy form it repeats.  Per query length, the exact distances of the
    windows MINDIST lets through are summed directly when fewer than
    ``DENSE`` of the (query, window) pairs pass, else from one dot product
    per window (numpy's matrix-product form); the two forms differ in their
    last bits, and both are computed as numpy computes them.  The words,
    PAA, breakpoints and MINDIST are :mod:`stylize.matchers.sax_words` (with
    its own guarantees); its functions are importable from here too.

Guarantees, each checked in tests/test_matchers_sax.py:

- the profiles are the textbook SAX profiles of tests/naive/sax.py (one
  window at a time) to 1e-9 relative, with the same best window, by either
  form of the exact distance (``test_profiles_equal_the_textbook_profile``);
- :func:`profiles` equals :func:`profiles_numpy` to the bit, for every
  ``DENSE`` and on a strided motion curve
  (``test_compiled_profiles_equal_the_numpy_form_to_the_bit``,
  ``test_compiled_profiles_equal_the_numpy_form_on_a_strided_motion_curve``);
- more PAA cells than a query's samples, or none, is a
  :class:`~common.errors.ToonfaceError`
  (``test_more_paa_segments_than_samples_or_none_are_project_errors``);
- ``sax_rank="mindist"`` gives MINDIST where the exact form gives a finite
  distance, and inf elsewhere (``test_mindist_rank_swaps_dist_and_tiebreak``),
  and the coverage then accepts the window of smallest MINDIST
  (``test_mindist_rank_accepts_the_smallest_mindist``), both in
  tests/test_matchers_paper_forms.py; Keogh's candidates are those of the
  loops of tests/naive/keogh.py (tests/test_matchers_keogh.py,
  ``test_sax_keogh_profiles_equal_the_naive_loops``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from common.errors import ToonfaceError
from stylize._pairwise import PAIRWISE_MAX
from stylize.matchers._keogh_kernel import whole_sax
from stylize.matchers._sax_kernel import sax_profiles
from stylize.matchers.keogh import keogh_profiles, split_keogh, variant_sizes
from stylize.matchers.sax_words import (
    _mean_std_rows,
    _mindists,
    _sq_table,
    breakpoints,
    paa_rows,
    sax_table,
    window_words_many,
)
from stylize.matchers.sax_words import _sum_sq_cells as _sum_sq_cells
from stylize.matchers.sax_words import mindist as mindist
from stylize.matchers.sax_words import paa_of as paa_of
from stylize.matchers.sax_words import sax_word as sax_word
from stylize.matchers.sax_words import window_words as window_words
from stylize.matchers.sax_words import znorm as znorm
from stylize.motion import MotionCurve
from stylize.params import DEFAULT_THRESHOLD, Params
from stylize.queries import KeoghQuery, Profile, Query

#: the Params fields this matcher reads (stylize.matchers.Matcher); defaults are Params'
PARAMETERS: tuple[str, ...] = ("alphabet", "paa", "threshold", "sax_rank")
TAKES_FREE = False  # it computes every span; the coverage skips those over covered edges
_D = Params()

FLAT = 0.01
DENSE = 0.25  # above this fraction of windows passing MINDIST, exact distances by one matrix product
RANKS = ("exact", "mindist")


def profiles_numpy(
    motion: MotionCurve,
    queries: Sequence[Query],
    *,
    alphabet: int = _D.alphabet,
    paa: int = _D.paa,
    threshold: float = DEFAULT_THRESHOLD["sax"],
    cache: dict | None = None,
) -> list[Profile]:
    """:func:`profiles` in numpy: the form that :mod:`stylize.matchers._sax_kernel` repeats.

    Queries of equal length are handled together; ``cache`` (a dict, per
    motion curve) keeps the windows' SAX words between calls.  :func:`profiles`
    hands it the lengths the kernel does not take (a single window, whose
    matrix product numpy does by BLAS).

    Returns
    -------
    list of Profile
        ``dist`` = exact z-normalised Euclidean distance / sqrt(n) where
        both it and ``MINDIST / sqrt(n)`` are within ``threshold`` (else
        inf), ``tiebreak`` = ``MINDIST / sqrt(n)``.
    """
    breakpoints(alphabet)  # validates
    table = sax_table(alphabet)
    p = motion.p
    flat = FLAT * motion.range
    cache = {} if cache is None else cache
    by_m: dict[int, list[int]] = {}
    for i, qq in enumerate(queries):
        if paa > qq.m:
            raise ToonfaceError(f"SAX: w={paa} PAA segments is more than the {qq.m} samples of a segment")
        by_m.setdefault(qq.m, []).append(i)
    out: list[Profile | None] = [None] * len(queries)
    missing = [m for m in by_m if ("sax", m, paa, alphabet, flat) not in cache]
    if missing:  # the windows' words of every new length at once
        for m, ww in zip(missing, window_words_many(p, missing, paa, alphabet, flat), strict=True):
            cache[("sax", m, paa, alphabet, flat)] = ww
    pc = np.ascontiguousarray(p)
    # the query words of every length first, then their MINDISTs of all lengths in one pass
    zq: dict[int, tuple[NDArray[np.float64], NDArray[np.int64]]] = {}
    for m, idx in by_m.items():
        Q = np.stack([queries[i].q for i in idx])
        qmu, qsd = _mean_std_rows(Q)
        qflat = qsd[:, 0] < flat
        ZQ = (Q - qmu) / np.where(qflat[:, None], 1.0, qsd)
        ZQ[qflat] = 0.0
        zq[m] = ZQ, np.searchsorted(breakpoints(alphabet), paa_rows(ZQ, paa), side="right")
    mds = _mindists(table, {m: (zq[m][1], cache[("sax", m, paa, alphabet, flat)][0]) for m in by_m}, paa)
    for m, idx in by_m.items():
        _, mu, sd = cache[("sax", m, paa, alphabet, flat)]
        # every length-m window as a row (sliding_window_view without its checks)
        win = np.ndarray((p.size - m + 1, m), dtype=pc.dtype, buffer=pc, strides=(pc.strides[0],) * 2)
        ZQ = zq[m][0]
        md = mds[m]
        dist = np.full(md.shape, np.inf)
        passed = md <= threshold
        n_pass = int(np.count_nonzero(passed))
        if n_pass and n_pass < DENSE * passed.size:
            # few windows pass the lower bound: exact distance for those only
            b, r = np.nonzero(passed)
            fl = sd[r] < flat
            zw = (win[r] - mu[r, None]) / np.where(fl, 1.0, sd[r])[:, None]
            zw[fl] = 0.0
            ed = np.sqrt(np.sum((zw - ZQ[b]) ** 2, axis=1) / m)
            dist[b, r] = np.where(ed <= threshold, ed, np.inf)
        elif n_pass:
            # most pass (a coarse word): one matrix product is cheaper than gathering windows
            wflat = sd < flat
            zq2 = np.sum(ZQ * ZQ, axis=1, keepdims=True)
            zw2 = np.where(wflat, 0.0, float(m))[None, :]
            dot = (ZQ @ win.T) / np.where(wflat, 1.0, sd)[None, :]  # sum(zq) = 0 removes the mean
            dot[:, wflat] = 0.0
            ed = np.sqrt(np.maximum(zq2 + zw2 - 2 * dot, 0.0) / m)
            dist = np.where(passed & (ed <= threshold), ed, np.inf)
        starts = np.arange(md.shape[1])
        for row, i in enumerate(idx):
            qq = queries[i]
            out[i] = Profile(qq, starts, starts + qq.span, dist[row], md[row])
    return [pr for pr in out if pr is not None]


def profiles(
    motion: MotionCurve,
    queries: Sequence[Query],
    *,
    alphabet: int = _D.alphabet,
    paa: int = _D.paa,
    threshold: float = DEFAULT_THRESHOLD["sax"],
    sax_rank: str = _D.sax_rank,
) -> list[Profile]:
    """SAX profiles of every query (module docstring), ranked as ``sax_rank`` says.

    Plain queries go to :func:`_exact_profiles`; :class:`~stylize.queries.KeoghQuery`
    ones to :func:`stylize.matchers.keogh.keogh_profiles`.  With ``sax_rank="exact"``
    (the default) and no Keogh query this is :func:`_exact_profiles` itself.
    """
    if sax_rank not in RANKS:
        raise ToonfaceError(f"SAX: unknown sax_rank {sax_rank!r} (use {' or '.join(RANKS)})")
    plain, keogh = split_keogh(queries)
    if not keogh:
        out = _exact_profiles(motion, queries, alphabet=alphabet, paa=paa, threshold=threshold)
        return out if sax_rank == "exact" else [_ranked(pr) for pr in out]
    out = [None] * len(queries)
    plain_q = [queries[i] for i in plain]
    done = _exact_profiles(motion, plain_q, alphabet=alphabet, paa=paa, threshold=threshold)
    for i, pr in zip(plain, done, strict=True):
        out[i] = pr if sax_rank == "exact" else _ranked(pr)
    done = _keogh(motion, [queries[i] for i in keogh], alphabet, paa, threshold, sax_rank)  # type: ignore[misc]
    for i, pr in zip(keogh, done, strict=True):
        out[i] = pr
    return out  # type: ignore[return-value]


def _ranked(pr: Profile) -> Profile:
    """The profile ranked by MINDIST: ``dist`` = MINDIST where the exact form's ``dist`` is
    finite (both within the threshold), inf elsewhere; ``tiebreak`` = the exact distance."""
    ok = np.isfinite(pr.dist)
    md = np.where(ok, pr.tiebreak, np.inf)
    return Profile(pr.query, pr.starts, pr.ends, md, pr.dist, pr.path, pr.scales)


def _keogh(
    motion: MotionCurve,
    queries: Sequence[KeoghQuery],
    alphabet: int,
    paa: int,
    threshold: float,
    sax_rank: str,
) -> list[Profile]:
    """Keogh's candidates (module docstring): parts by :func:`profiles`, wholes by ``whole_sax``."""
    bp = breakpoints(alphabet)
    sq = _sq_table(alphabet)
    p = np.ascontiguousarray(motion.p, dtype=np.float64)
    flat = FLAT * motion.range
    for kq in queries:
        if paa > kq.left + int(kq.mids[0]) + kq.right + 1:
            raise ToonfaceError(
                f"SAX: w={paa} PAA segments is more than the "
                f"{kq.left + int(kq.mids[0]) + kq.right + 1} samples of a segment"
            )

    def parts(pqs: list[Query]) -> list[Profile]:
        got: list[Profile | None] = [None] * len(pqs)
        by_w: dict[int, list[int]] = {}
        for i, pq in enumerate(pqs):
            by_w.setdefault(min(paa, pq.m), []).append(i)
        for w, idx in by_w.items():
            sub = [pqs[i] for i in idx]
            rows = profiles(motion, sub, alphabet=alphabet, paa=w, threshold=threshold, sax_rank=sax_rank)
            for i, pr in zip(idx, rows, strict=True):
                got[i] = pr
        return got  # type: ignore[return-value]

    def whole(kq: KeoghQuery, starts: NDArray[np.int64], vidx: NDArray[np.int64]):
        ed, md = whole_sax(p, kq.flat, kq.first, variant_sizes(kq), starts, vidx, paa, bp, sq, flat)
        ok = (ed <= threshold) & (md <= threshold)
        if sax_rank == "exact":
            return np.where(ok, ed, np.inf), md
        return np.where(ok, md, np.inf), ed

    return keogh_profiles(motion, queries, parts, whole)


def _exact_profiles(
    motion: MotionCurve,
    queries: Sequence[Query],
    *,
    alphabet: int = _D.alphabet,
    paa: int = _D.paa,
    threshold: float = DEFAULT_THRESHOLD["sax"],
) -> list[Profile]:
    """SAX profiles of plain queries ranked by the exact distance (module docstring).

    One compiled pass (:func:`stylize.matchers._sax_kernel.sax_profiles`) for
    every query shorter than the motion curve.  A query as long as the
    motion curve (a single window, whose product numpy does by BLAS) or
    longer than ``PAIRWISE_MAX`` samples goes to :func:`profiles_numpy`.
    The windows' words are computed afresh in each call (cheaper than a
    cache: most lengths of a call are new to the motion curve).

    Returns
    -------
    list of Profile
        ``dist`` = exact z-normalised Euclidean distance / sqrt(n) where
        both it and ``MINDIST / sqrt(n)`` are within ``threshold`` (else
        inf), ``tiebreak`` = ``MINDIST / sqrt(n)``.
    """
    bp = breakpoints(alphabet)  # validates
    if paa < 1:
        raise ToonfaceError(f"SAX: w={paa} PAA segments; w must be at least 1")
    p = np.ascontiguousarray(motion.p, dtype=np.float64)
    n = p.size
    flat = FLAT * motion.range
    by_m: dict[int, list[int]] = {}
    numpy_rows: list[int] = []
    for i, qq in enumerate(queries):
        m = qq.q.size
        if paa > m:
            raise ToonfaceError(f"SAX: w={paa} PAA segments is more than the {m} samples of a segment")
        if m < n and m <= PAIRWISE_MAX:
            by_m.setdefault(m, []).append(i)
        else:
            numpy_rows.append(i)
    out: list[Profile | None] = [None] * len(queries)
    if numpy_rows:
        done = profiles_numpy(
            motion, [queries[i] for i in numpy_rows], alphabet=alphabet, paa=paa, threshold=threshold
        )
        for i, pr in zip(numpy_rows, done, strict=True):
            out[i] = pr
    if by_m:
        order = [i for idx in by_m.values() for i in idx]
        qflat = np.concatenate([queries[i].q for i in order]).astype(np.float64, copy=False)
        ms = np.fromiter(by_m, dtype=np.int64, count=len(by_m))
        counts = np.fromiter(map(len, by_m.values()), dtype=np.int64, count=len(by_m))
        dist, tie = sax_profiles(
            p, qflat, ms, counts, paa, bp, _sq_table(alphabet), flat, float(threshold), float(DENSE)
        )
        # starts, and starts + span, as views of one range (the values of np.arange(nwin) + span)
        ranges = np.arange(2 * n + 1)
        lo = 0
        for m, idx in by_m.items():
            nwin, hi = n - m + 1, lo + len(idx)
            s = ranges[:nwin]
            for i, d, t in zip(idx, dist[lo:hi, :nwin], tie[lo:hi, :nwin], strict=True):
                qq = queries[i]
                e = ranges[qq.span : qq.span + nwin] if 0 <= qq.span <= n else s + qq.span
                out[i] = Profile(qq, s, e, d, t)
            lo = hi
    return [pr for pr in out if pr is not None]
