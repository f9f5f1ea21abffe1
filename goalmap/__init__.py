"""goalmap: mapping human instructions to robot policies through goals.

A reference implementation of "A self-supervised method for mapping human
instructions to robot policies": instruction -> goal (a learned distance
function and the cross-entropy method) -> policy (a buffer of goal-policy
pairs filled by a Goal Exploration Process).

Extension points, each a record or a class registered in one place:
environments (:func:`goalmap.envs.register_environment`; one from any
Gymnasium environment with :func:`goalmap.envs.adapter.from_gymnasium`),
demonstrators (:func:`goalmap.envs.demonstrators.register_demonstrator`),
trajectory encoders (:func:`goalmap.method.encoders.register_encoder`),
variants of the method (:func:`goalmap.method.variants.register_variant`)
and experiments (:func:`goalmap.experiments.register_experiment`). The
method end to end on one task is :func:`follow_task`.
"""

from goalmap import envs  # noqa: F401  (registers the environments and their Gymnasium ids)
from goalmap.core.policies import MLPPolicy
from goalmap.core.trajectories import Demos, Trajectories
from goalmap.core.version import __version__
from goalmap.envs import Environment, register_environment
from goalmap.envs.adapter import from_gymnasium
from goalmap.envs import human  # noqa: F401  (registers the human-like demonstrators)
from goalmap.envs.demonstrators import Demonstrator, register_demonstrator
from goalmap.method import autoencoder, keypoints, via  # noqa: F401  (register the encoders of those names)
from goalmap.method.buffer import Buffer
from goalmap.method.encoders import register_encoder
from goalmap.method.exploration import GEPConfig, explore, random_search
from goalmap.method.follower import FollowerConfig, InstructionFollower
from goalmap.method.pipeline import FollowRun, follow_task
from goalmap.method.protocol import Follower
from goalmap.method.variants import Variant, register_variant
from goalmap.tasks import Task, make_task
from goalmap.tasks.profiles import Profile, get_profile

__all__ = [
    "Buffer", "Demonstrator", "Demos", "Environment", "FollowRun", "Follower", "FollowerConfig", "GEPConfig",
    "InstructionFollower", "MLPPolicy", "Profile", "TASK_NAMES", "Task", "Trajectories", "Variant", "explore",
    "follow_task", "from_gymnasium", "get_profile", "make_task", "random_search", "register_demonstrator",
    "register_encoder", "register_environment", "register_variant", "__version__",
]


def __getattr__(name):
    if name == "TASK_NAMES":  # every registered task, at the time of asking
        return envs.task_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
