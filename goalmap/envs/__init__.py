"""The environments: one record per arena (:class:`Environment`), registered with goalmap and Gymnasium.

Importing this package registers the paper's two arenas, MassPoint and
Reacher, each with a goal task and a trajectory task, under the Gymnasium
ids ``goalmap/MassPointGoal-v0``, ``goalmap/MassPointTraj-v0``,
``goalmap/ReacherGoal-v0`` and ``goalmap/ReacherTraj-v0``. Add an arena of
your own with :func:`register_environment` (see :mod:`goalmap.envs.base`).
A third arena comes with goalmap but is registered only once asked for by
name: Gymnasium-Robotics' PointMaze (:mod:`goalmap.envs.pointmaze`; tasks
``pointmaze-goal``, ``pointmaze-traj`` and the larger maze's
``pointmaze_medium-goal``, ``pointmaze_medium-traj``; the ``[robotics]`` extra).

MuJoCo renders headless here (``MUJOCO_GL=egl``) unless the variable is set
already: the one place goalmap sets it.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless MuJoCo rendering, before mujoco is imported

from goalmap.envs.base import (  # noqa: E402
    ACTION_SPACES,
    KINDS,
    OPTIONAL_ENVIRONMENTS,
    Budgets,
    DemoConfig,
    Environment,
    environment_names,
    get_environment,
    load_optional,
    optional_task_names,
    register_environment,
    split_task_name,
    task_names,
    unregister_environment,
)
from goalmap.envs.masspoint import MASSPOINT, MassPointGoalEnv, MassPointTrajEnv  # noqa: E402
from goalmap.envs.reacher import REACHER, ReacherGoalEnv, ReacherTrajEnv  # noqa: E402

#: The Gymnasium ids of the built-in environments and their classes.
ENV_IDS = {env_id: env.entry_points[kind] for env in (MASSPOINT, REACHER) for kind, env_id in env.env_ids.items()}

__all__ = ["ACTION_SPACES", "ENV_IDS", "KINDS", "MASSPOINT", "OPTIONAL_ENVIRONMENTS", "REACHER", "Budgets",
           "DemoConfig", "Environment", "MassPointGoalEnv", "MassPointTrajEnv", "ReacherGoalEnv", "ReacherTrajEnv",
           "environment_names", "get_environment", "load_optional", "optional_task_names", "register_environment",
           "split_task_name", "task_names", "unregister_environment"]
