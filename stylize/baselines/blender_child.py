"""The Decimate baseline's Blender side: ``python -m stylize.baselines.blender_child JOB.json OUT.json``.

Imports bpy (the one place in stylize/ that does, always in this child
process).  For every take of the job, each channel's dense samples become
an F-curve on a custom property of one object, keyed as Blender keys a
value (Bezier, auto-clamped handles), and Blender's own Graph Editor
Decimate (``bpy.ops.graph.decimate``) runs on it alone: mode RATIO to keep
exactly ``keys`` keys (``factor = (n - keys + 0.5) / n``; Blender removes
``ceil(n * factor)`` of the n selected keys in float32, so the half key makes
the count exact) or mode ERROR with ``remove_error_margin``.  The operator
needs a Graph Editor: the window Blender keeps in background mode gets one
area switched to it, passed through ``temp_override``.  The kept keys come
back as Blender's arrays (co, handles, interpolation, handle types) in
``OUT.json``; :mod:`stylize.baselines.decimate` turns them into curves.
``tests/test_baselines.py`` runs it.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any


def _graph_editor(bpy: Any) -> dict[str, Any]:
    win = bpy.context.window_manager.windows[0]
    area = win.screen.areas[0]
    area.type = "GRAPH_EDITOR"
    space = area.spaces.active
    space.mode = "FCURVES"
    space.dopesheet.show_only_selected = False
    space.dopesheet.show_hidden = True
    region = next(r for r in area.regions if r.type == "WINDOW")
    return {"window": win, "screen": win.screen, "area": area, "region": region}


def _decimate_take(bpy: Any, job: dict[str, Any], ctx: dict[str, Any]) -> dict[str, Any]:
    import numpy as np

    obj = bpy.data.objects.new("toonface-decimate", None)
    bpy.context.scene.collection.objects.link(obj)
    obj.animation_data_create()
    action = bpy.data.actions.new("toonface-decimate")
    obj.animation_data.action = action
    fcurves = {}
    for name, samples in job["curves"].items():
        obj[name] = 0.0
        fc = action.fcurve_ensure_for_datablock(obj, f'["{name}"]')
        t = np.asarray(samples["t"], float)
        v = np.asarray(samples["v"], float)
        fc.keyframe_points.add(t.size)
        fc.keyframe_points.foreach_set("co", np.column_stack([t, v]).ravel())
        for kp in fc.keyframe_points:
            kp.interpolation = "BEZIER"
            kp.handle_left_type = kp.handle_right_type = "AUTO_CLAMPED"
        fc.update()
        fcurves[name] = fc
    targets = job.get("keys") or {}
    out = {}
    for name, fc in fcurves.items():
        for other in fcurves.values():
            other.select = other is fc
        for kp in fc.keyframe_points:
            kp.select_control_point = True
        n = len(fc.keyframe_points)
        with bpy.context.temp_override(**ctx):
            if job.get("error") is not None:
                bpy.ops.graph.decimate(mode="ERROR", remove_error_margin=float(job["error"]))
            elif name in targets and targets[name] < n:
                bpy.ops.graph.decimate(mode="RATIO", factor=(n - targets[name] + 0.5) / n)
        m = len(fc.keyframe_points)
        arrays = {}
        for attr in ("co", "handle_left", "handle_right"):
            a = np.zeros(2 * m, np.float32)
            fc.keyframe_points.foreach_get(attr, a)
            arrays[attr] = a.astype(float).tolist()
        arrays["interpolation"] = [kp.interpolation for kp in fc.keyframe_points]
        arrays["handle_types"] = [kp.handle_right_type for kp in fc.keyframe_points]
        out[name] = arrays
    bpy.data.objects.remove(obj)
    bpy.data.actions.remove(action)
    return out


def main(argv: list[str]) -> int:
    job_path, out_path = Path(argv[0]), Path(argv[1])
    jobs = json.loads(job_path.read_text(encoding="utf-8"))
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    ctx = _graph_editor(bpy)
    results = [_decimate_take(bpy, job, ctx) for job in jobs]
    tmp = out_path.with_name(out_path.name + ".tmp")
    tmp.write_text(json.dumps(results), encoding="utf-8")
    tmp.replace(out_path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
