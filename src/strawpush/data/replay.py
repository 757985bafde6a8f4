"""Recorded push episodes read for replay: an episode file or a dataset folder -> a
:class:`~strawpush.robots.replay.ReplayEpisode` (plain arrays in memory) and the
:class:`~strawpush.robots.replay.ReplayRobot` / :class:`~strawpush.robots.replay.ReplaySensor`
that play it back in lockstep.

The robots layer plays arrays back and reads no files; finding and reading the episode (any
file the dataset store wrote, simulated or real) is here.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from strawpush.core.errors import ConfigError
from strawpush.data.item_checks import load_item
from strawpush.data.store import Dataset
from strawpush.robots.config import ReplayConfig
from strawpush.robots.replay import ReplayEpisode, ReplayRobot, ReplaySensor

__all__ = ["open_replay", "read_episode"]


def read_episode(path: Path | str, episode: int = 0) -> ReplayEpisode:
    """Episode ``episode`` of the dataset folder ``path`` (or the episode file ``path``) in
    memory, ready to play back; the file is checked as every read of an item file is
    (:func:`~strawpush.data.item_checks.load_item`)."""
    f = p = Path(path)
    if not p.is_file() and not p.is_dir():
        raise ConfigError(f"replay.path {str(p)!r} is neither an episode file nor a dataset folder")
    if p.is_dir():
        ds = Dataset.open(p)
        if ds.kind != "push":
            raise ConfigError(f"replay.path {str(p)!r} is a {ds.kind!r} dataset; replay needs push")
        f = ds.item_path(episode)
        if not f.exists():
            done = sorted(ds.done())
            have = f"{done[0]}..{done[-1]} ({len(done)} episodes)" if done else "none"
            raise ConfigError(f"replay: {p} has no episode {episode}; it has {have}")
    item = load_item(f, "push")
    return ReplayEpisode(item.arrays, item.meta, path=f)


def open_replay(
    config: ReplayConfig | Path | str, episode: int | None = None
) -> tuple[ReplayRobot, ReplaySensor]:
    """A robot and a sensor sharing one episode (``config.episode``, or ``episode``)."""
    cfg: Any = config if isinstance(config, ReplayConfig) else ReplayConfig(path=str(config))
    ep = read_episode(cfg.path, cfg.episode if episode is None else episode)
    return ReplayRobot(ep), ReplaySensor(ep)
