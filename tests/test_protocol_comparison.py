"""protocol.comparison.verdicts: the report's sentence per matcher names the output closest to the library."""

from __future__ import annotations

from protocol.comparison import verdicts


def row(group: str, method: str, style: float, rms: float = 0.01, keys: float = 500.0) -> dict:
    return {"group": group, "method": method, "style_distance": style, "rms": rms, "keys": keys}


def test_the_closest_method_is_named_with_its_distance_and_cost():
    rows = [row("hmm", "hmm", 0.140, 0.02), row("hmm", "bridge", 0.150), row("hmm", "decimate", 0.41)]
    (own,) = verdicts(rows)
    assert "hmm itself is closest" in own and "(style distance 0.140, ahead of bridge (0.150))" in own
    assert "its RMS is 2.0x Decimate's" in own
    (other,) = verdicts([row("sax", "sax", 0.152), row("sax", "bridge", 0.149, 0.012)])
    assert "bridge is closer to the library than sax (style distance 0.149 against 0.152)" in other


def test_distances_that_round_alike_get_the_decimals_that_tell_them_apart():
    (tie,) = verdicts([row("hmm", "hmm", 0.15071), row("hmm", "bridge", 0.15124)])
    assert "(style distance 0.1507, ahead of bridge (0.1512))" in tie
    (closer,) = verdicts([row("sax", "sax", 0.151234), row("sax", "bridge", 0.151231)])
    assert "style distance 0.15123 against 0.15123" in closer  # at most five decimals
