"""The stylizer: dense mocap curves to sparse curves in an artist's style (Ruhland et al. 2017).

:func:`stylize.pipeline.stylize` is the entry point.  Its rooms, in the
order a take goes through them: :mod:`stylize.params` (every parameter, its
default once), :mod:`stylize.motion` (the motion curve),
:mod:`stylize.segmentation` (the dictionary of example segments),
:mod:`stylize.queries` (segments stretched onto motion frames; profiles and
matches), :mod:`stylize.matchers` (distance, SAX, HMM-Viterbi behind one
``Matcher``), :mod:`stylize.coverage` (greedy, longest first),
:mod:`stylize.warping` (C1 joins and gap bridges), :mod:`stylize.couple`,
:mod:`stylize.driver` (the channels on one worker or many),
:mod:`stylize.report` (the report's figures) and :mod:`stylize.polish` (the
protocol's refined takes).  ``toonface stylize`` is :mod:`stylize.cli`.
"""
