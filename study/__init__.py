"""toonface study stage: the paper's blocked, randomized 7-point Likert experiment in PsychoPy.

Public API (imported lazily, so ``import study`` loads neither psychopy nor pandas):

- :func:`load_study_config` (``study.config``): the ``[study]`` and ``[simulation]`` tables.
- :func:`find_clips`, :func:`build_schedule`, :func:`expected_answers`,
  :func:`write_conditions_csv` (``study.design``): the trial schedule, no window.
- :class:`ResponseStore`, :func:`response_path` (``study.store``): the psych-DS response files.
- :class:`Observer`, :func:`load_observer`, :func:`sample_ratings` (``study.observer``): the model
  observer, the one rating model of simulated participants (ratings from the clip's properties).
- :func:`simulate_participants` (``study.simulate``): simulated sessions of the real experiment.
- :func:`run_session` (``study.experiment``, imports psychopy): one session in one window.
- :func:`run_headless_session` (``study.headless``): a simulated participant's session, no window.
- The checks before a session (``study.launch`` runs them in order): ``study.preflight``
  (display, clips), ``study.audio`` (backend, device), ``study.session_setup`` (participant, resume).
"""

from __future__ import annotations

import importlib

_API = {
    "load_study_config": "study.config",
    "study_protocol_from_dict": "study.config",
    "load_rating_model": "study.config",
    "StudyConfig": "study.config",
    "SimulationConfig": "study.config",
    "RatingModel": "study.config",
    "find_clips": "study.design",
    "build_schedule": "study.design",
    "expected_answers": "study.design",
    "write_conditions_csv": "study.design",
    "ResponseStore": "study.store",
    "response_path": "study.store",
    "Observer": "study.observer",
    "load_observer": "study.observer",
    "sample_ratings": "study.observer",
    "simulate_participants": "study.simulate",
    "run_session": "study.experiment",
    "run_headless_session": "study.headless",
}

__all__ = sorted(_API)


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'study' has no attribute {name!r}")
