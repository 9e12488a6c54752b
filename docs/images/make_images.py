"""Regenerate the render images of the docs (runs Blender in child processes).

    .venv/bin/python docs/images/make_images.py

- ``toonface-head.png``: the procedural head at rest, happy and angry (320x240 each);
- ``livelink-sheet.png``: contact sheet of the real Live Link Face take, mocap
  (one key per frame) against the distance-matcher stylization with the
  embedded anger examples.

Live Link Face recording from JMTechArt/Pipeline-Examples (MIT, (c) 2023 JMTechArt).
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
sys.path.insert(0, str(REPO))

from PIL import Image, ImageDraw  # noqa: E402

from curves.formats import read_take, write_take  # noqa: E402
from curves.model import Curve, Key, Take  # noqa: E402
from render.clips import render_clips  # noqa: E402
from render.sheet import _font, contact_sheet  # noqa: E402

LIVELINK = (
    REPO.parent
    / "shared"
    / "data"
    / "external"
    / "livelinkface-jmtechart"
    / "MySlate_3_Jason_Millers_iPhone.csv"
)
POSES = {
    "at rest": {},
    "happy": {"mouthSmileLeft": 1, "mouthSmileRight": 1, "cheekSquintLeft": 0.6, "cheekSquintRight": 0.6,
              "jawOpen": 0.35, "browInnerUp": 0.3},
    "angry": {"browDownLeft": 1, "browDownRight": 1, "noseSneerLeft": 0.6, "noseSneerRight": 0.6,
              "mouthFrownLeft": 0.8, "mouthFrownRight": 0.8, "eyeSquintLeft": 0.5, "eyeSquintRight": 0.5,
              "mouthUpperUpLeft": 0.5, "mouthUpperUpRight": 0.5, "jawOpen": 0.15},
}  # fmt: skip


def pose_take() -> Take:
    names = sorted({n for p in POSES.values() for n in p})
    poses = list(POSES.values())
    curves = {n: Curve(n, [Key(float(i), float(p.get(n, 0.0)), "constant") for i, p in enumerate(poses)])
              for n in names}  # fmt: skip
    return Take(curves, fps=24.0)


def main() -> int:
    from stylize.pipeline import stylize
    from stylize.synthetic import load_database  # the embedded hand-keyed examples

    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        write_take(pose_take(), t / "poses.json")
        mocap = read_take(LIVELINK)
        stylized, _ = stylize(mocap, load_database(), "distance", emotion="anger")
        write_take(stylized, t / "distance.json")
        clips = [
            {"clip_id": "poses", "take": "poses.json", "condition": "poses", "emotion": "none"},
            {"clip_id": "mocap", "take": str(LIVELINK), "condition": "mocap", "emotion": "anger"},
            {"clip_id": "distance", "take": "distance.json", "condition": "distance", "emotion": "anger"},
        ]
        manifest = {"schema": "toonface.stimuli/1", "render": {"width": 320, "height": 240}, "clips": clips}
        (t / "stimuli.json").write_text(json.dumps(manifest), encoding="utf-8")
        summary = render_clips(t / "stimuli.json", t / "clips", jobs=2, keep_frames=True)
        if summary.failed:
            print(summary.failed, file=sys.stderr)
            return 1
        frames = sorted((t / "clips" / "poses.frames").glob("f_*.png"))
        tiles = [Image.open(f).convert("RGB") for f in frames]
        w, h = tiles[0].size
        head = Image.new("RGB", (w * len(tiles), h + 22), (255, 255, 255))
        draw = ImageDraw.Draw(head)
        for i, (label, tile) in enumerate(zip(POSES, tiles, strict=True)):
            head.paste(tile, (i * w, 22))
            draw.text((i * w + 8, 3), label, fill=(0, 0, 0), font=_font(15))
        head.save(HERE / "toonface-head.png", optimize=True)
        contact_sheet(t / "clips" / "manifest.json", HERE / "livelink-sheet.png", columns=6, thumb_width=160,
                      clip_ids=["mocap", "distance"])  # fmt: skip
    print(HERE / "toonface-head.png", HERE / "livelink-sheet.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
