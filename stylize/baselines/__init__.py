"""What a user would pick instead of the stylizer, run the same way and reported the same way.

- ``bridge``: the pipeline with matching switched off, every span bridged
  (:func:`stylize.pipeline.stylize` with ``method="bridge"``): the ablation;
- ``decimate``: Blender's own Graph Editor Decimate on the mocap keyed as
  Blender keys it (auto-clamped Beziers), to a key count per channel or to an
  error margin (:mod:`stylize.baselines.decimate`, which runs Blender in a
  child process, :mod:`stylize.baselines.blender_child`);
- ``cartoon``: the Cartoon Animation Filter of Wang, Drucker, Agrawala and
  Cohen (SIGGRAPH 2006) on every channel (:mod:`stylize.baselines.cartoon`),
  then Blender's Decimate to a comparable key count.
"""
