"""The environments: one record per arena (:class:`Environment`), registered with goalmap and Gymnasium.

Importing this package registers the paper's two arenas, MassPoint and
Reacher, each with a goal task and a trajectory task, under the Gymnasium
ids ``goalmap/MassPointGoal-v0``, ``goalmap/MassPointTraj-v0``,
``goalmap/ReacherGoal-v0`` and ``goalmap/ReacherTraj-v0``. Add an arena of
your own with :func:`register_environment` (see :mod:`goalmap.envs.base`).

MuJoCo renders headless here (``MUJOCO_GL=egl``) unless the variable is set
already: the one place goalmap sets it.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless MuJoCo rendering, before mujoco is imported

from goalmap.envs.base import (  # noqa: E402
    ACTION_SPACES,
    KINDS,
    Budgets,
    DemoConfig,
    Environment,
    environment_names,
    get_environment,
    register_environment,
    split_task_name,
    task_names,
    unregister_environment,
)
from goalmap.envs.masspoint import MASSPOINT, MassPointGoalEnv, MassPointTrajEnv  # noqa: E402
from goalmap.envs.reacher import REACHER, ReacherGoalEnv, ReacherTrajEnv  # noqa: E402

#: The Gymnasium ids of the built-in environments and their classes.
ENV_IDS = {env_id: env.entry_points[kind] for env in (MASSPOINT, REACHER) for kind, env_id in env.env_ids.items()}

__all__ = ["ACTION_SPACES", "ENV_IDS", "KINDS", "MASSPOINT", "REACHER", "Budgets", "DemoConfig", "Environment",
           "MassPointGoalEnv", "MassPointTrajEnv", "ReacherGoalEnv", "ReacherTrajEnv", "environment_names",
           "get_environment", "register_environment", "split_task_name", "task_names", "unregister_environment"]
