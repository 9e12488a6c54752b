"""Coverage: accept matches longest segment first, without overlap.

The paper searches the dictionary "in decreasing order of length" and deletes
every point of the motion curve not part of a matching pattern.  We make that
precise as a greedy pass over the dictionary (the profiles arrive longest
segment first):

1. for each example segment, every candidate span of every one of its
   scaled queries whose interior is still uncovered and whose distance is at
   most ``threshold`` is eligible (two matches may share their end sample:
   that is where they join);
2. ``search="best"`` accepts the eligible span of smallest distance (the
   paper's argmin r*), ``search="first"`` the earliest one (the paper's
   "first below a threshold", a faster, looser search);
3. the span is marked covered and the pass continues until the curve is
   covered or the dictionary is exhausted.

What no segment covers is closed by :func:`stylize.warping.bridge_gap`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from stylize.errors import ToonfaceError
from stylize.matchers import Match, Profile

Search = Literal["best", "first"]


def cover(
    n_samples: int, profiles: Sequence[Profile], *, threshold: float, search: Search = "best"
) -> list[Match]:
    """Greedy, non-overlapping selection of matches (module docstring).

    Parameters
    ----------
    n_samples : int
        Length of the motion curve.
    profiles : sequence of Profile
        In dictionary order (longest segment first); consecutive profiles of
        the same segment are its scaled variants.
    threshold : float
        Largest accepted distance, on the matcher's scale.
    search : {"best", "first"}

    Returns
    -------
    list of Match
        Sorted by start sample.
    """
    if search not in ("best", "first"):
        raise ToonfaceError(f"unknown search {search!r} (use best or first)")
    used = np.zeros(max(n_samples - 1, 0), dtype=np.int64)  # edge i joins samples i and i+1
    cs = np.zeros(n_samples, dtype=np.int64)
    matches: list[Match] = []
    i = 0
    while i < len(profiles) and not used.all():
        seg = profiles[i].query.segment
        group = []
        while i < len(profiles) and profiles[i].query.segment is seg:
            group.append(profiles[i])
            i += 1
        best: tuple[float, float, float] | None = None
        pick: tuple[Profile, int] | None = None
        for pr in group:
            ok = (cs[pr.ends] - cs[pr.starts] == 0) & (pr.dist <= threshold)
            idx = np.flatnonzero(ok)
            if idx.size == 0:
                continue
            tb = pr.tiebreak[idx] if pr.tiebreak is not None else np.zeros(idx.size)
            if search == "best":
                j = idx[np.lexsort((tb, pr.dist[idx]))[0]]
                key = (float(pr.dist[j]), float(tb[np.searchsorted(idx, j)]), float(pr.starts[j]))
            else:
                order = np.lexsort((tb, pr.dist[idx], pr.starts[idx]))
                j = idx[order[0]]
                key = (float(pr.starts[j]), float(pr.dist[j]), float(tb[order[0]]))
            if best is None or key < best:
                best, pick = key, (pr, int(j))
        if pick is None:
            continue
        pr, j = pick
        s, e = int(pr.starts[j]), int(pr.ends[j])
        used[s:e] = 1
        cs[1:] = np.cumsum(used)
        tau, frames = pr.time_map(j)
        matches.append(Match(seg, s, e, pr.query.scale, float(pr.dist[j]), tau, frames))
    matches.sort(key=lambda m: m.start)
    return matches
