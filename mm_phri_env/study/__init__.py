"""Studies of resolvers against simulated users.

This package exports the episode log (:func:`record_episode`, :class:`EpisodeLog`); the study's
configuration, runner and summary live in :mod:`mm_phri_env.study.config`,
:mod:`mm_phri_env.study.runner` and :mod:`mm_phri_env.study.summary` (``scripts/evaluate.py``
drives them), imported from their modules.
"""

from mm_phri_env.episode_log import FIELDS, EpisodeLog, record_episode

__all__ = ["FIELDS", "EpisodeLog", "record_episode"]
