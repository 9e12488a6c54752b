"""Newman-Keuls by the textbook recipe, with loops and scipy's exact studentized range.

Order the means; test the widest range first with the critical value of
its span; a range inside a non-significant range is not tested and counts
as not different (Keuls 1952; Winer 1991, sec. 3.10).
"""

from __future__ import annotations

from functools import cache

from scipy.stats import studentized_range


@cache
def critical_value(step, df, alpha):
    """The table entry q(alpha; step, df)."""
    return studentized_range.ppf(1 - alpha, step, df)


def naive_newman_keuls(means, ns, ms_error, df, alpha=0.05):
    """means, ns: lists.  Returns {(i, j): (q, step, p, significant)} with i, j original indices."""
    order = sorted(range(len(means)), key=lambda i: means[i])
    k = len(means)
    result = {}
    blocked = set()  # (lo, hi) positions inside a non-significant range
    for width in range(k - 1, 0, -1):
        for lo in range(k - width):
            hi = lo + width
            a, b = order[lo], order[hi]
            step = sum(1 for m in means if means[a] <= m <= means[b])
            se = (ms_error / 2 * (1 / ns[a] + 1 / ns[b])) ** 0.5
            q = abs(means[b] - means[a]) / se
            p = studentized_range.sf(q, step, df)
            tested = (lo, hi) not in blocked
            sig = tested and q > critical_value(step, df, alpha)
            if not sig:
                for x in range(lo, hi + 1):
                    for y in range(x + 1, hi + 1):
                        blocked.add((x, y))
            result[(b, a)] = (q, step, p, sig)
    return result
