"""Studies of resolvers against simulated users: the episode log (and, later, the runner)."""

from mm_phri_env.study.episode_log import FIELDS, EpisodeLog, record_episode

__all__ = ["FIELDS", "EpisodeLog", "record_episode"]
