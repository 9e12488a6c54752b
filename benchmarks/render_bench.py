"""Benchmark: seconds per frame of toonface clips against a bare Blender scene of the same meshes.

    .venv/bin/python benchmarks/render_bench.py [--frames 40] [--json out.json]

Two child processes (bpy is imported only there):

1. *toonface*: start Python + bpy, build the procedural head, write the real
   Live Link take (dense mocap, one key per frame) as a layered action, and
   render ``--frames`` frames at 320x240 and 640x480 with Workbench through
   ``render.batch.render_frames`` (the code path of ``toonface render clips``).
   Then it replaces every animated object by a static copy of its evaluated
   mesh (no shape keys, drivers or actions), and saves that scene.
2. *bare*: a fresh Blender opens that .blend and renders the same frames
   with plain ``frame_set`` + ``render.render`` (no toonface code at all).

The ratio toonface/bare is the harness's overhead per frame (shape keys,
drivers, action evaluation, the Python loop).  Peak memory is each child's
maximum resident set size.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LIVELINK = (
    REPO.parent
    / "shared"
    / "data"
    / "external"
    / "livelinkface-jmtechart"
    / "MySlate_3_Jason_Millers_iPhone.csv"
)
SIZES = ((320, 240), (640, 480))


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def child_toonface(out: Path, static_blend: Path, frames: int) -> None:
    t_start = time.perf_counter()
    import bpy

    t_bpy = time.perf_counter()
    from curves.formats import read_take
    from render import action as A
    from render import batch as B
    from render import rig as R
    from render import scene as S

    scene = S.reset_scene()
    rig = R.procedural_rig()
    S.configure(scene, S.RenderSettings(width=320, height=240))
    S.head_camera(scene)
    t_rig = time.perf_counter()
    take = read_take(LIVELINK)
    A.apply_take(take, rig)
    t_take = time.perf_counter()
    short = type(take)({n: c.copy(keys=c.keys[:frames]) for n, c in take.curves.items()}, take.fps, take.rig)
    result = {"import_bpy_s": t_bpy - t_start, "build_rig_s": t_rig - t_bpy, "apply_take_s": t_take - t_rig,
              "take_keys": take.key_count, "frames": frames}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for w, h in SIZES:
            scene.render.resolution_x, scene.render.resolution_y = w, h
            B.render_frames(short, Path(tmp), None, "bench")  # warm-up pass excluded below
            t0 = time.perf_counter()
            B.render_frames(short, Path(tmp), None, "bench")
            result[f"toonface_{w}x{h}_s_per_frame"] = (time.perf_counter() - t0) / frames
    t0 = time.perf_counter()
    for _rep in range(5):  # scene update alone: the action, 52 shape keys, drivers
        for i in range(frames):
            scene.frame_set(i)
    result["toonface_frame_set_ms"] = (time.perf_counter() - t0) / (5 * frames) * 1e3
    # the same picture without toonface: static copies of the evaluated meshes
    scene.frame_set(0)
    dg = bpy.context.evaluated_depsgraph_get()
    for ob in [o for o in scene.objects if o.type == "MESH"]:
        me = bpy.data.meshes.new_from_object(ob.evaluated_get(dg), preserve_all_data_layers=False)
        static = bpy.data.objects.new(ob.name + "_static", me)
        scene.collection.objects.link(static)
        static.matrix_world = ob.matrix_world.copy()
        bpy.data.objects.remove(ob)
    for ob in [o for o in scene.objects if o.type == "EMPTY"]:
        bpy.data.objects.remove(ob)
    for act in list(bpy.data.actions):
        bpy.data.actions.remove(act)
    bpy.ops.wm.save_as_mainfile(filepath=str(static_blend))
    result["toonface_peak_rss_mb"] = _peak_mb()
    out.write_text(json.dumps(result))


BARE = """
import json, resource, sys, tempfile, time
t_start = time.perf_counter()
import bpy
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
frames = int(sys.argv[3])
scene = bpy.context.scene
result = {"bare_open_s": time.perf_counter() - t_start}
with tempfile.TemporaryDirectory() as tmp:
    for w, h in ((320, 240), (640, 480)):
        scene.render.resolution_x, scene.render.resolution_y = w, h
        for rep in range(2):
            t0 = time.perf_counter()
            for i in range(frames):
                scene.frame_set(i)
                scene.render.filepath = f"{tmp}/f_{i:05d}.png"
                bpy.ops.render.render(write_still=True)
        result[f"bare_{w}x{h}_s_per_frame"] = (time.perf_counter() - t0) / frames
t0 = time.perf_counter()
for rep in range(5):
    for i in range(frames):
        scene.frame_set(i)
result["bare_frame_set_ms"] = (time.perf_counter() - t0) / (5 * frames) * 1e3
result["bare_peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
open(sys.argv[2], "w").write(json.dumps(result))
"""


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--frames", type=int, default=40)
    p.add_argument("--json", type=Path, help="also write the figures here")
    p.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.child:
        child_toonface(Path(a.child[0]), Path(a.child[1]), a.frames)
        return 0
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join(filter(None, (str(REPO), os.environ.get("PYTHONPATH"))))
    )
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, __file__, "--frames", str(a.frames), "--child", str(t / "a.json"),
                        str(t / "static.blend")], check=True, capture_output=True,
                       env=env)  # fmt: skip
        wall_a = time.perf_counter() - t0
        bare = [sys.executable, "-c", BARE, str(t / "static.blend"), str(t / "b.json"), str(a.frames)]
        subprocess.run(bare, check=True, capture_output=True)
        r = json.loads((t / "a.json").read_text()) | json.loads((t / "b.json").read_text())
    r["toonface_child_wall_s"] = wall_a
    r["load_average_1min_after"] = os.getloadavg()[0]
    r["cpus"] = os.cpu_count()
    r["start_blender_and_build_rig_s"] = r["import_bpy_s"] + r["build_rig_s"]
    for w, h in SIZES:
        r[f"ratio_{w}x{h}"] = r[f"toonface_{w}x{h}_s_per_frame"] / r[f"bare_{w}x{h}_s_per_frame"]
    print(f"{'':28s}{'toonface':>10s}{'bare':>10s}{'ratio':>8s}")
    for w, h in SIZES:
        print(f"s/frame {w}x{h:<19d}{r[f'toonface_{w}x{h}_s_per_frame']:10.3f}"
              f"{r[f'bare_{w}x{h}_s_per_frame']:10.3f}{r[f'ratio_{w}x{h}']:8.2f}")  # fmt: skip
    print(
        f"frame_set (scene update) {r['toonface_frame_set_ms']:.2f} ms, bare {r['bare_frame_set_ms']:.3f} ms"
    )
    print(
        f"import bpy {r['import_bpy_s']:.2f} s, build rig {r['build_rig_s']:.2f} s, "
        f"write take ({r['take_keys']} keys) {r['apply_take_s']:.2f} s"
    )
    print(f"peak RSS: toonface {r['toonface_peak_rss_mb']:.0f} MB, bare {r['bare_peak_rss_mb']:.0f} MB")
    print(f"load average {r['load_average_1min_after']:.1f} on {r['cpus']} CPUs (other work slows all)")
    if a.json:
        a.json.write_text(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
