"""The method end to end on one task: check, explore, fit, follow (what ``goalmap follow`` runs).

:func:`follow_task` is the library's one pipeline: it refuses a request that
cannot fit in memory before any compute, draws the demonstrations, explores
with the task's own Goal Exploration Process (:func:`~goalmap.method.exploration.explore_for`:
uniform goals on goal tasks, goals focused by the demonstrations' shapes on
trajectory tasks), fits the follower (an English one for a task of
sentences, :func:`goalmap.method.say.fit_english`), follows every
instruction and returns a :class:`FollowRun`. The command line parses,
calls it and formats what it returns; the book's chapters call it where they
follow the method's defaults.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from goalmap.core.checks import check_int
from goalmap.core.io import write_bytes_atomic
from goalmap.core.trajectories import Demos, Trajectories
from goalmap.method.buffer import Buffer
from goalmap.method.follower import InstructionFollower
from goalmap.method.follower_config import FollowerConfig

__all__ = ["FollowRun", "available_memory", "check_memory", "follow_task"]


def available_memory() -> int | None:
    """Bytes of memory available to this process now (``None`` if the system does not say)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(task, budget_steps: int, demos: int) -> None:
    """Refuse, before exploring, a request whose buffer and demonstrations cannot fit in memory."""
    steps = task.max_steps + 1
    per_entry = steps * 2 * 4 + (task.param_dim + task.goal_dim) * 8 + 16  # obs, params, goal, length
    need = 2 * budget_steps * per_entry  # every entry may take one step; storage grows by doubling
    need += task.n_instructions * demos * (steps * 2 * 4 + task.max_steps * task.act_dim * 4 + 16)
    have = available_memory()
    if have is not None and need > have:
        raise ValueError(f"--budget-steps {budget_steps:,} and --demos {demos:,} need up to {need / 2**30:.1f} GiB; "
                         f"{have / 2**30:.1f} GiB are available")


@dataclass
class FollowRun:
    """What :func:`follow_task` made and measured."""

    task: object
    """The task (a :class:`goalmap.tasks.Task`)."""
    demos: Demos
    """The demonstrations the follower learnt from (and, on trajectory tasks, GEP explored towards)."""
    buffer: Buffer
    """The buffer GEP filled."""
    follower: InstructionFollower
    """The fitted follower."""
    scores: np.ndarray
    """``(n_instructions,)`` the task metric of every instruction followed (lower is better)."""
    trajectories: Trajectories
    """The trajectories followed, one per instruction."""
    search: str
    """The goal search used (``"cem"`` or ``"enumerate"``)."""
    demos_per_instruction: int
    """Demonstrations drawn per instruction."""
    seconds: dict = field(default_factory=dict)
    """Wall-clock seconds of ``"explore"`` (demonstrations included) and ``"fit"``."""
    splits: dict | None = None
    """For a task of English sentences: each split of its sentences followed
    (:func:`goalmap.tasks.splits.evaluate_splits`); ``None`` otherwise."""

    @property
    def success(self) -> np.ndarray:
        """``(n_instructions,)`` whether each instruction was followed within the task's threshold."""
        return self.task.success(self.scores)

    def save(self, path, *, budget_steps: int, seed: int) -> Path:
        """Save the follower to the folder ``path`` (its English instruction set too), then ``scores.json``."""
        path = Path(path)
        self.follower.save(path)
        if self.task.language is not None:
            from goalmap.method.say import save_language

            save_language(self.task, path)
        result = {"task": self.task.name, "budget_steps": int(budget_steps), "demos": int(self.demos_per_instruction),
                  "seed": int(seed), "search": self.search, "scores": self.scores.tolist(),
                  "success": self.success.tolist(), "meanings": list(self.task.meanings)}
        write_bytes_atomic(path / "scores.json", json.dumps(result, indent=1).encode())
        return path


def follow_task(task, budget_steps: int, demos: int, *, seed: int = 0, search: str | None = None,
                config: FollowerConfig | None = None, progress: bool = False) -> FollowRun:
    """Check, explore ``budget_steps`` environment steps, fit on ``demos`` demonstrations per instruction, follow.

    ``search`` (``"cem"``, ``"enumerate"`` or ``None``: the task kind's
    default) chooses the goal search; ``config``, the follower's settings
    (default: :class:`FollowerConfig`'s). Every random draw flows from
    ``seed``: two calls with the same arguments return the same scores, bit
    for bit.
    """
    from goalmap.method.exploration import explore_for

    budget_steps = check_int(budget_steps, "budget_steps", 1)
    demos = check_int(demos, "demos", 1)
    check_memory(task, budget_steps, demos)
    t0 = time.perf_counter()
    shown = task.demonstrate(demos, seed=seed)  # also what GEP explores towards on trajectory tasks
    buffer = explore_for(task, budget_steps, shown, seed=seed, progress=progress)
    t1 = time.perf_counter()
    if task.language is None:
        follower = InstructionFollower(config, progress=progress).fit(task, buffer, shown, seed=seed)
    else:
        from goalmap.method.say import fit_english

        follower = fit_english(task, buffer, shown, seed=seed, config=config, progress=progress)
    t2 = time.perf_counter()
    scores, trajectories = follower.follow(task, search=search, seed=seed)
    splits = None
    if task.language is not None:
        from goalmap.tasks.splits import evaluate_splits

        splits = evaluate_splits(task, lambda c, i: follower.follow_codes(task, c, i, search=search, seed=seed)[0])
    return FollowRun(task=task, demos=shown, buffer=buffer, follower=follower, scores=np.asarray(scores),
                     trajectories=trajectories, search=search or follower.config.search, demos_per_instruction=demos,
                     seconds={"explore": t1 - t0, "fit": t2 - t1}, splits=splits)
