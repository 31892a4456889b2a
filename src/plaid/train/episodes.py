"""What a training run's episodes did between two updates: the reward and its terms per env
step, falls, stalls, sinks, physics errors, the terrain level, and the finished episodes' length
and return."""

from __future__ import annotations

from plaid.task.reward import TERMS


class EpisodeStats:
    """Means of the per-step reward terms and finished episodes since the last pop: a row of
    ``progress.csv`` per update."""

    def __init__(self):
        self._reset()

    def _reset(self):
        self.n = 0
        self.sums = {k: 0.0 for k in ("reward",) + TERMS}
        self.falls = 0
        self.stalls = 0
        self.sinks = 0
        self.hanging = None  # counted where the reward charges hanging soles (training.foothold)
        self.errors = 0
        self.level = 0.0
        self.episodes = 0
        self.lengths = 0.0
        self.returns = 0.0

    def add(self, reward, info) -> None:
        self.n += len(reward)
        self.sums["reward"] += float(reward.sum())
        for k in TERMS:
            self.sums[k] += float(info[k].sum())
        self.falls += int(info["fallen"].sum())
        self.stalls += int(info["stalled"].sum())
        self.sinks += int(info["sunk"].sum())
        if "hanging_soles" in info:
            self.hanging = (self.hanging or 0) + int(info["hanging_soles"].sum())
        self.level += float(info["level"].sum())
        self.errors += int(info["physics_error"].sum())
        if "ended_episode" in info:
            done, ended = info["_ended_episode"], info["ended_episode"]
            self.episodes += int(done.sum())
            self.lengths += float(ended["l"][done].sum())
            self.returns += float(ended["r"][done].sum())

    def pop(self) -> dict[str, float]:
        out = {k: v / max(self.n, 1) for k, v in self.sums.items()}
        out.update(falls=self.falls, stalls=self.stalls, sinks=self.sinks,
                   physics_errors=self.errors,
                   level=self.level / max(self.n, 1), episodes=self.episodes,
                   episode_length=self.lengths / self.episodes if self.episodes else float("nan"),
                   episode_return=self.returns / self.episodes if self.episodes else float("nan"))
        if self.hanging is not None:  # hanging soles per env step, where the reward counts them
            out["hanging_soles"] = self.hanging / max(self.n, 1)
        self._reset()
        return out
