"""Full O(n * M^2) Viterbi, every jump k > j allowed, and the paper's lambda.

References for stylize/matchers/hmm.py.
"""

from __future__ import annotations

import itertools
import math


def viterbi(phi_p, p, phi_q, q, lam):
    """Best cost ending at every state, its first state, and the state path ending at each.

    Transition T(i, j, k) = | |p(j) - p(k)| - lam |q(i) - q(i+1)| | for k > j, inf otherwise;
    emission ||phi_q(i) - phi_p(j)||; every state may be the first (free start).
    Ties keep the smallest previous state j.
    """
    m, n = len(p), len(q)

    def emis(i, j):
        return math.sqrt(sum((a - b) ** 2 for a, b in zip(phi_q[i], phi_p[j], strict=True)))

    cost = [emis(0, j) for j in range(m)]
    paths = [[j] for j in range(m)]
    for i in range(1, n):
        dq = lam * abs(q[i] - q[i - 1])
        new_cost, new_paths = [], []
        for k in range(m):
            best, arg = math.inf, None
            for j in range(k):
                c = cost[j] + abs(abs(p[j] - p[k]) - dq)
                if c < best:
                    best, arg = c, j
            if arg is None:
                new_cost.append(math.inf)
                new_paths.append(None)
            else:
                new_cost.append(best + emis(i, k))
                new_paths.append([*paths[arg], k])
        cost, paths = new_cost, new_paths
    return cost, paths


def paper_lambda(p, q):
    """The paper's lambda, term by term: sqrt(sum (p(i) - p(i+1))^2) / sqrt(sum (q(j) - q(j+1))^2)."""
    num = math.sqrt(sum((a - b) ** 2 for a, b in itertools.pairwise(p)))
    den = math.sqrt(sum((a - b) ** 2 for a, b in itertools.pairwise(q)))
    return num / den
