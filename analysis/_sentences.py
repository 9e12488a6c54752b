"""Post hoc sentences for the tables, written from Newman-Keuls results.

The paper's Table 1 says, e.g., "Artist-created animations were rated most
expressive; synthesized and motion-capture animations were similar." and
the text adds the p bound ("p < 0.0002 for all").  The sentences here are
built the same way from the stepwise decisions: the group not separated
from the highest mean, the p bound of its comparisons with the others, and
how the rest split into homogeneous subsets.
"""

from __future__ import annotations

import math

import numpy as np

from analysis._posthoc import NewmanKeuls
from data_schema.names import CONDITION_NAMES, EMOTION_ADJECTIVES

ADJECTIVES: dict[str, str] = {
    "expressive": "most expressive",
    "appealing": "most appealing",
    "cartoony": "most cartoony",
    "message": "best at conveying the message",
}
LOW: dict[str, str] = {
    "expressive": "least expressive",
    "appealing": "least appealing",
    "cartoony": "least cartoony",
    "message": "worst at conveying the message",
}
COMPARATIVE: dict[str, str] = {
    "expressive": "more expressive",
    "appealing": "more appealing",
    "cartoony": "more cartoony",
    "message": "better at conveying the message",
}


def p_upper(p: float) -> str:
    """A round upper bound for p values, as the paper prints them ("p < 0.0002")."""
    if p < 1e-4:
        return "p < 0.0001"
    e = math.floor(math.log10(p))
    b = math.ceil(p / 10**e - 1e-9) * 10**e
    if b == 10 ** (e + 1) and b >= 1:
        return "p < 1"
    return f"p < {_fixed(b)}"


def p_lower(p: float) -> str:
    """A round lower bound ("p > 0.065")."""
    e = math.floor(math.log10(max(p, 1e-300)))
    b = math.floor(p / 10 ** (e - 1) + 1e-9) * 10 ** (e - 1)
    return f"p > {_fixed(b)}"


def p_equal(p: float) -> str:
    """``p = 0.0148`` with three significant digits, ``p ≈ 0`` below 0.00001."""
    if p < 5e-6:
        return "p ≈ 0"
    return f"p = {_fixed(p, sig=3)}"


def _fixed(x: float, sig: int = 1) -> str:
    if x == 0:
        return "0"
    d = max(0, sig - 1 - math.floor(math.log10(abs(x))))
    s = f"{x:.{d}f}"
    return s.rstrip("0").rstrip(".") if "." in s else s


def _join(words: list[str]) -> str:
    if len(words) <= 1:
        return "".join(words)
    return ", ".join(words[:-1]) + " and " + words[-1]


def _label(nk: NewmanKeuls, i: int, factors: list[str]) -> str:
    lv = nk.levels(i)
    parts = []
    for f in factors:
        v = lv[f]
        if f == "condition":
            parts.append(CONDITION_NAMES.get(v, str(v)))
        elif f == "emotion":
            parts.append(EMOTION_ADJECTIVES.get(v, str(v)))
        else:
            parts.append(str(v))
    return " ".join(parts)


def _cap(s: str) -> str:
    return s[:1].upper() + s[1:]


class _View:
    """The means of ``nk`` with fixed levels of some factors, with the stepwise decisions of the full test."""

    def __init__(self, nk: NewmanKeuls, fixed: dict[str, object]):
        self.nk = nk
        keep = np.ones(len(nk.means), dtype=bool)
        for f, v in fixed.items():
            keep &= (nk.means[f] == v).to_numpy()
        self.labels = [int(i) for i in nk.means.index[keep]]  # ascending means
        self.pair = {}
        for r in nk.pairs.itertuples():
            self.pair[(r.a, r.b)] = self.pair[(r.b, r.a)] = (bool(r.significant), float(r.p))

    def sig(self, a: int, b: int) -> bool:
        return self.pair[(a, b)][0]

    def p(self, a: int, b: int) -> float:
        return self.pair[(a, b)][1]

    def top_group(self) -> list[int]:
        """The highest mean and every lower mean it is not separated from, down to the first that differs."""
        order = self.labels[::-1]
        group = [order[0]]
        for x in order[1:]:
            if all(not self.sig(x, g) for g in group):
                group.append(x)
            else:
                break
        return group

    def bottom_group(self, among: list[int]) -> list[int]:
        order = [x for x in self.labels if x in among]
        group = [order[0]]
        for x in order[1:]:
            if all(not self.sig(x, g) for g in group):
                group.append(x)
            else:
                break
        return group


def condition_sentence(nk: NewmanKeuls, question: str, fixed: dict[str, object], subject: str) -> str:
    """Describe the animation types' ranking (within fixed levels of the other factors).

    The sentence follows the paper's post hoc prose: which animation type(s)
    were rated highest, that they did not differ from each other and
    differed from all others (with the p bound), then how the others
    compare: similar, only one or two pairs differing (with their p), or
    which were rated lowest.
    """
    v = _View(nk, fixed)
    others = [f for f in nk.factors if f not in fixed]
    top = v.top_group()
    rest = [x for x in v.labels[::-1] if x not in top]
    names = [_label(nk, x, others) for x in top]
    out = f"{subject}{_join(names)} animations were rated {ADJECTIVES.get(question, 'highest')}"
    inner = [(a, b) for i, a in enumerate(top) for b in top[i + 1 :]]
    if inner:
        out += f" and did not differ ({p_lower(min(v.p(a, b) for a, b in inner))})"
    if not rest:
        return out + "."
    cross = [(t, r) for t in top for r in rest]
    if all(v.sig(t, r) for t, r in cross):
        bound = p_upper(max(v.p(t, r) for t, r in cross))
        out += (
            f"; {'both' if len(top) == 2 else 'they'} differed from all others ({bound})"
            if inner
            else (f" ({bound} for all)")
        )
    if len(rest) == 1:
        return out + "."
    pairs = [(a, b) for i, a in enumerate(rest) for b in rest[i + 1 :]]
    diffs = [(a, b) for a, b in pairs if v.sig(a, b)]
    rest_names = [_label(nk, x, others) for x in rest]
    if not diffs:
        return out + f"; {_join(rest_names)} were rated similarly."
    if len(diffs) <= 2:
        said = " and ".join(
            f"{_label(nk, a, others)} differed from {_label(nk, b, others)} ({p_equal(v.p(a, b))})"
            for a, b in diffs
        )
        return out + f"; of the others, only {said}."
    bottom = v.bottom_group(rest)
    low = LOW.get(question, "lowest")
    return out + f"; {_join([_label(nk, x, others) for x in bottom])} animations were rated {low}."


def two_level_sentence(nk: NewmanKeuls, question: str, fixed: dict[str, object], subject: str) -> str:
    """Describe a comparison that does not involve the animation type (emotion, sex)."""
    v = _View(nk, fixed)
    others = [f for f in nk.factors if f not in fixed]
    order = v.labels[::-1]
    hi, lo = order[0], order[-1]

    def name(x):
        lv = nk.levels(x)
        words = []
        for f in others:
            if f == "emotion":
                words.append(EMOTION_ADJECTIVES.get(lv[f], str(lv[f])) + " animations")
            elif f == "sex":
                words.append(f"{lv[f]} participants")
            else:
                words.append(str(lv[f]))
        return " ".join(words)

    if len(order) == 2 and others == ["sex"]:
        # participants are not what is rated: say who rated higher
        hi_sex, lo_sex = nk.levels(hi)["sex"], nk.levels(lo)["sex"]
        if v.sig(hi, lo):
            return (
                f"{subject}{hi_sex} participants rated the animations {COMPARATIVE.get(question, 'higher')} "
                f"than {lo_sex} participants did ({p_equal(v.p(hi, lo))})."
            )
        return f"{subject}{hi_sex} and {lo_sex} participants did not differ ({p_lower(v.p(hi, lo))})."
    if len(order) == 2:
        if v.sig(hi, lo):
            return (
                f"{subject}{name(hi)} were rated {COMPARATIVE.get(question, 'higher')} than {name(lo)} "
                f"({p_equal(v.p(hi, lo))})."
            )
        return f"{subject}{name(hi)} and {name(lo)} did not differ ({p_lower(v.p(hi, lo))})."
    top = v.top_group()
    verb = "was" if len(top) == 1 else "were"
    return f"{subject}{_join([name(x) for x in top])} {verb} rated {ADJECTIVES.get(question, 'highest')}."


def posthoc_sentence(nk: NewmanKeuls, question: str) -> str:
    """The post hoc sentence of one significant effect."""
    factors = nk.factors
    split = [f for f in factors if f != "condition"] if "condition" in factors else factors[1:]
    if not split:
        if "condition" in factors:
            return _cap(condition_sentence(nk, question, {}, ""))
        return _cap(two_level_sentence(nk, question, {}, ""))
    combos = nk.means[split].drop_duplicates().to_dict("records")
    parts = []
    for combo in combos:
        who = []
        for f, lv in combo.items():
            if f == "emotion":
                who.append(f"for {EMOTION_ADJECTIVES.get(lv, lv)} animations")
            elif f == "sex":
                who.append(f"for {lv} participants")
            else:
                who.append(f"for {f} {lv}")
        subject = " and ".join(who) + ", "
        if "condition" in factors:
            parts.append(condition_sentence(nk, question, combo, subject))
        else:
            parts.append(two_level_sentence(nk, question, combo, subject))
    return " ".join(_cap(p) for p in parts)
