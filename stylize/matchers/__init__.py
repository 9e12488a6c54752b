"""The one matcher interface: ``distance``, ``sax`` and ``hmm`` behind :class:`Matcher`.

A matcher compares every :class:`~stylize.queries.Query` (an example segment
stretched onto a number of motion frames) with every subsequence of a
:class:`~stylize.motion.MotionCurve` and returns one
:class:`~stylize.queries.Profile` per query: a distance for each candidate
span.  :mod:`stylize.coverage` then accepts matches longest segment first
without overlap, and :mod:`stylize.warping` replaces each matched span by the
segment's keys.  The distance and SAX matchers also take a
:class:`~stylize.queries.KeoghQuery` (``scaling="keogh"``, made by
:func:`~stylize.queries.make_queries`): its profile has a candidate per start
where q_l matches, each with its own end, time map (``Profile.path``) and
ScalingFactor (:mod:`stylize.matchers.keogh`).

Each matcher module declares the :class:`~stylize.params.Params` fields it
reads (``PARAMETERS``) and whether it takes the coverage's uncovered edges
(``TAKES_FREE``); its ``profiles`` has no other keyword.  ``MATCHERS[name]``
is the :class:`Matcher` of a method; calling it with a parameter the method
does not declare is a :class:`~common.errors.ToonfaceError`
(``tests/test_stylize.py::test_matcher_refuses_unknown_parameter``).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from common.errors import ToonfaceError
from data_schema.names import MATCHER_METHODS
from stylize.motion import MotionCurve
from stylize.queries import Profile, Query

__all__ = ["MATCHERS", "Matcher", "matcher"]

Request = tuple[MotionCurve, Sequence[Query], Mapping[str, Any]]


@dataclass(frozen=True)
class Matcher:
    """A method's ``profiles`` with the parameters it declares.

    ``profiles_many`` answers several channels' requests at once; a matcher
    module may define its own (the HMM runs them in one Viterbi pass), which
    must equal ``profiles`` request by request, to the bit.
    """

    name: str
    parameters: tuple[str, ...]
    takes_free: bool
    _profiles: Callable[..., list[Profile]]
    _many: Callable[[Sequence[Request]], list[list[Profile]]] | None = None

    def check(self, keywords: Mapping[str, Any]) -> None:
        """Raise :class:`ToonfaceError` for a keyword this matcher does not take."""
        allowed = set(self.parameters) | ({"free"} if self.takes_free else set())
        unknown = sorted(set(keywords) - allowed)
        if unknown:
            raise ToonfaceError(
                f"{self.name} matcher: unknown parameter {unknown[0]!r} "
                f"(it takes {', '.join(sorted(allowed))})"
            )

    def __call__(self, motion: MotionCurve, queries: Sequence[Query], **keywords: Any) -> list[Profile]:
        self.check(keywords)
        return self._profiles(motion, queries, **keywords)

    def profiles_many(self, requests: Sequence[Request]) -> list[list[Profile]]:
        """Every request's profiles, in order."""
        for _, _, kw in requests:
            self.check(kw)
        if self._many is not None:
            return self._many(requests)
        return [self._profiles(m, q, **kw) for m, q, kw in requests]

    def keywords(self, params: Any, free: Any = None) -> dict[str, Any]:
        """The declared fields of ``params`` (a resolved :class:`~stylize.params.Params`), plus ``free``."""
        kw = {name: getattr(params, name) for name in self.parameters}
        if self.takes_free and free is not None:
            kw["free"] = free
        return kw


def matcher(method: str) -> Matcher:
    """The :class:`Matcher` of ``method`` (its module is imported on first use)."""
    if method not in MATCHER_METHODS:
        raise ToonfaceError(f"unknown method {method!r} (use {', '.join(MATCHER_METHODS)})")
    if method not in _LOADED:
        mod = importlib.import_module(_MODULES[method])
        _LOADED[method] = Matcher(
            method,
            tuple(mod.PARAMETERS),
            bool(mod.TAKES_FREE),
            mod.profiles,
            getattr(mod, "profiles_many", None),
        )
    return _LOADED[method]


_MODULES = {
    "distance": "stylize.matchers.distance",
    "sax": "stylize.matchers.sax",
    "hmm": "stylize.matchers.hmm",
}
_LOADED: dict[str, Matcher] = {}


class _Registry(Mapping[str, Matcher]):
    """``MATCHERS[name]``: :func:`matcher` as a read-only mapping of the methods."""

    def __getitem__(self, method: str) -> Matcher:
        return matcher(method)

    def __iter__(self):
        return iter(MATCHER_METHODS)

    def __len__(self) -> int:
        return len(MATCHER_METHODS)


MATCHERS: Mapping[str, Matcher] = _Registry()
