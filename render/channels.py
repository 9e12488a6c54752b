"""ARKit channel names and the spelling map from a take's channels to a rig's controls.

The Live Link Face take carries the 52 ARKit blendshapes (``EyeBlinkLeft`` ...
``TongueOut``, PascalCase in the CSV, camelCase in Apple's documentation) and
nine rotations in radians (``HeadYaw`` ... ``RightEyeRoll``).  Rigs spell the
same controls in many ways: ``eyeBlinkLeft``, ``EyeBlinkLeft``,
``eyeBlink_L``, ``eye_blink_l``.  :func:`canonical_name` reduces every
spelling to one key and :func:`map_channels` pairs a take's channels with a
rig's controls, returning the channels the rig lacks so that a caller can
report them (they are never dropped silently).

Side convention
    ``Left``/``Right`` are the *character's* sides, as in ARKit.  For a face
    looking at the camera, the character's left is on the image's right.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

from curves.arkit import ARKIT_SHAPES as ARKIT_BLENDSHAPES
from curves.arkit import LIVELINK_ROTATIONS as ROTATIONS

# ARKIT_BLENDSHAPES: the 52 ARKit blendshapes, in the order of the Live Link Face CSV;
# ROTATIONS: head and eye rotations in radians, which rigs apply to head and eyes.
# Both come from curves.arkit, the one place that spells them.

#: toonface's own control: volume-preserving squash (<0) and stretch (>0) of the head.
SQUASH_STRETCH = "squashStretch"

#: Every channel the procedural head understands.
CONTROLS: tuple[str, ...] = ARKIT_BLENDSHAPES + ROTATIONS + (SQUASH_STRETCH,)

_SIDE = re.compile(r"(?:[_.\s-]((?i:left|right|l|r))|(?<=[a-z0-9])(L|R)|(Left|Right|LEFT|RIGHT))$")


def canonical_name(name: str) -> str:
    """One spelling for every way a rig writes an ARKit control.

    Lower case, separators removed, and a trailing side (``Left``, ``_L``,
    ``.l``, ``_right``, ``R``) becomes ``left``/``right``.  A bare trailing
    ``l``/``r`` counts as a side only after a separator or a capital letter
    (``eyeBlink_L``, ``eyeBlinkL``), so ``jawForward`` stays itself.

    Examples
    --------
    >>> canonical_name("eyeBlink_L") == canonical_name("EyeBlinkLeft")
    True
    >>> canonical_name("mouthSmile.R")
    'mouthsmileright'
    """
    s = name.strip()
    m = _SIDE.search(s)
    side = ""
    if m:
        token = next(g for g in m.groups() if g is not None).lower()
        side = "left" if token.startswith("l") else "right"
        s = s[: m.start()]
    return re.sub(r"[^a-z0-9]", "", s.lower()) + side


@dataclass
class ChannelMap:
    """How a take's channels reach a rig's controls.

    Attributes
    ----------
    pairs : dict
        Take channel -> rig control name, for every channel the rig has.
    missing : list
        Take channels the rig lacks (reported; the rest still render).
    unused : list
        Rig controls no take channel drives (they stay at rest).
    """

    pairs: dict[str, str] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    unused: list[str] = field(default_factory=list)


def map_channels(
    channels: Iterable[str],
    controls: Iterable[str],
    explicit: Mapping[str, str] | None = None,
) -> ChannelMap:
    """Pair take channels with rig controls through :func:`canonical_name`.

    Parameters
    ----------
    channels : iterable of str
        The take's channel names.
    controls : iterable of str
        The rig's control names (shape keys, custom properties).
    explicit : mapping, optional
        Take channel -> rig control pairs that win over spelling (e.g.
        ``{"browDownLeft": "Angry"}`` for a rig with non-ARKit shapes).

    Returns
    -------
    ChannelMap
    """
    controls = list(controls)
    by_canon: dict[str, str] = {}
    for c in controls:
        by_canon.setdefault(canonical_name(c), c)
    explicit = dict(explicit or {})
    out = ChannelMap()
    for ch in channels:
        if ch in explicit:
            if explicit[ch] in controls:
                out.pairs[ch] = explicit[ch]
            else:
                out.missing.append(ch)
            continue
        hit = by_canon.get(canonical_name(ch))
        if hit is None:
            out.missing.append(ch)
        else:
            out.pairs[ch] = hit
    used = set(out.pairs.values())
    out.unused = [c for c in controls if c not in used]
    return out
