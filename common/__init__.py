"""The ground floor every package stands on: the project error, atomic writes, the CLI parser.

:mod:`common.errors` (:class:`~common.errors.ToonfaceError`, ``run_cli``),
:mod:`common.atomic` (``atomic_write``, ``atomic_path``) and
:mod:`common.cli` (:class:`~common.cli.Parser`).  It imports no other package
of the project.
"""
