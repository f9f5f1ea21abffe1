"""Tasks: an arena, a kind of task and an instruction set, made into what the method and the baselines take.

:mod:`~goalmap.tasks.task` builds a :class:`Task` (``make_task("masspoint-goal")``);
:mod:`~goalmap.tasks.kinds` holds what the two kinds of task (goal, trajectory) decide;
:mod:`~goalmap.tasks.profiles` holds the budgets of the quick and full profiles.
"""

from goalmap.core.trajectories import Demos, Trajectories  # noqa: F401  (a task's data types)
from goalmap.tasks.kinds import INSTRUCTION_SETS, KIND_SPECS, KindSpec, kind_spec, random_binary_codes
from goalmap.tasks.task import Task, make_task

__all__ = ["INSTRUCTION_SETS", "KIND_SPECS", "KindSpec", "Task", "kind_spec", "make_task", "random_binary_codes"]


def __getattr__(name):
    if name == "TASK_NAMES":  # the registered tasks, at the time of asking
        from goalmap.envs import task_names

        return task_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
