"""PPO's settings (:class:`PPOConfig`), the arenas' presets and the evaluation grid of :func:`goalmap.baselines.ppo.train`.

Stable-Baselines3's defaults for MassPoint, and rl-baselines3-zoo's tuned
``Reacher-v2`` entry for Reacher, with its observation and reward
normalisation (``normalize: true``): each arena's record holds its own
(``Environment.ppo``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields

import numpy as np

from goalmap.baselines.wrapper import REWARDS, check_task
from goalmap.core.checks import check_int, check_positive_int
from goalmap.tasks import Task

#: Step counts of experiment E1 (the book, chapters 6 to 9): the default evaluation grid.
EVAL_GRID = (1_000, 2_000, 5_000, 10_000, 20_000, 50_000, 100_000)

_SB3 = "Stable-Baselines3 PPO defaults"


@dataclass(frozen=True)
class PPOConfig:
    """PPO hyperparameters. The defaults are Stable-Baselines3's (used for MassPoint).

    :data:`REACHER_PPO` holds the rl-baselines3-zoo ``Reacher-v2`` entry; each
    field says where its two values come from.
    """

    source: str = _SB3
    """Where the values come from (recorded with every run)."""
    n_steps: int = 2048
    """Environment steps per rollout. SB3 default 2048; zoo Reacher-v2: 512."""
    batch_size: int = 64
    """Minibatch size. SB3 default 64; zoo Reacher-v2: 32."""
    n_epochs: int = 10
    """Passes over each rollout. SB3 default 10; zoo Reacher-v2: 5."""
    learning_rate: float = 3e-4
    """Adam step size (constant). SB3 default 3e-4; zoo Reacher-v2: 0.000104019."""
    gamma: float = 0.99
    """Discount. SB3 default 0.99; zoo Reacher-v2: 0.9."""
    gae_lambda: float = 0.95
    """GAE lambda. SB3 default 0.95; zoo Reacher-v2: 1.0."""
    clip_range: float = 0.2
    """PPO clip range (constant). SB3 default 0.2; zoo Reacher-v2: 0.3."""
    ent_coef: float = 0.0
    """Entropy bonus. SB3 default 0.0; zoo Reacher-v2: 7.52585e-08."""
    vf_coef: float = 0.5
    """Value-loss weight. SB3 default 0.5; zoo Reacher-v2: 0.950368."""
    max_grad_norm: float = 0.5
    """Gradient clipping. SB3 default 0.5; zoo Reacher-v2: 0.9."""
    net_arch: tuple = (64, 64)
    """Hidden tanh layers of the actor and of the critic. SB3 default for ``MlpPolicy``
    (64, 64); the zoo entry sets no ``policy_kwargs``, so the same."""
    normalize_obs: bool = False
    """``VecNormalize`` of the observations. SB3 default: none; zoo Reacher-v2
    ``normalize: true`` (observations and rewards, with the entry's gamma)."""
    normalize_reward: bool = False
    """``VecNormalize`` of the rewards (training only). SB3 default: none; zoo Reacher-v2: yes."""
    clip_obs: float = 10.0
    """Clip of the normalised observations (``VecNormalize`` default; used only when normalising)."""
    n_envs: int = 1
    """Parallel environments. SB3 default 1 (a single env); zoo Reacher-v2: 1."""
    charge_remaining: bool = True
    """The reward charges an early end for the rest of the horizon (ours, see the wrapper)."""
    scale_by_horizon: bool = True
    """The reward is divided by the horizon ``T`` (ours, see the wrapper)."""
    remaining_route: bool = True
    """Trajectory tasks: the reward counts the route left via the waypoint (ours, see the wrapper)."""
    torch_threads: int = 1
    """Torch CPU threads while training (ours: one was measured faster than two, see the benchmark)."""
    reward: str = "dense"
    """The reward (:data:`goalmap.baselines.wrapper.REWARDS`): ours (``"dense"``), or ``"benchmark"`` on an arena
    that comes from a benchmark with a dense reward of its own (PointMaze's, Gymnasium-Robotics). Recorded only
    where it is not ``"dense"``, so that the runs made before the field existed keep their ids."""

    def __post_init__(self):
        for name in ("n_steps", "batch_size", "n_epochs", "n_envs", "torch_threads"):
            v = getattr(self, name)
            check_positive_int(v, name)
        for name in ("learning_rate", "clip_range", "clip_obs"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        if not 0 < self.gamma <= 1 or not 0 <= self.gae_lambda <= 1:
            raise ValueError(f"gamma must lie in (0, 1] and gae_lambda in [0, 1], got {self.gamma}, {self.gae_lambda}")
        object.__setattr__(self, "net_arch", tuple(int(h) for h in self.net_arch))
        if self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {REWARDS}, got {self.reward!r}")

    @classmethod
    def for_task(cls, task: Task) -> "PPOConfig":
        """The configuration of ``task``'s arena: its record's ``ppo`` fields over these defaults.

        MassPoint's are :data:`MASSPOINT_PPO`, Reacher's :data:`REACHER_PPO`.
        """
        return cls(**{"source": _SB3, **check_task(task).environment.ppo})

    def to_dict(self) -> dict:
        """A JSON-ready dict."""
        d = asdict(self)
        d["net_arch"] = list(self.net_arch)
        if d["reward"] == "dense":  # the default, recorded only where it is not (the runs before it keep their ids)
            del d["reward"]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "PPOConfig":
        """The inverse of :meth:`to_dict`; unknown keys are an error."""
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise ValueError(f"unknown PPOConfig fields {sorted(unknown)}")
        return cls(**d)


def for_environment(name: str) -> PPOConfig:
    from goalmap.envs import get_environment

    return PPOConfig(**{"source": _SB3, **get_environment(name).ppo})


#: MassPoint: Stable-Baselines3's PPO defaults, unchanged (its record's ``ppo``).
MASSPOINT_PPO = for_environment("masspoint")

#: Reacher: rl-baselines3-zoo's tuned ``Reacher-v2`` PPO entry (Raffin, 2020; its record's ``ppo``).
REACHER_PPO = for_environment("reacher")


def eval_grid(budget_steps: int, eval_every=None, eval_at=None) -> list[int]:
    """The step counts at which :func:`train` evaluates (always ending at the budget).

    Default: the points of :data:`EVAL_GRID` below the budget, then the budget.
    ``eval_every=k``: every ``k`` steps. ``eval_at``: those step counts (0 is the
    untrained policy).
    """
    if eval_every is not None and eval_at is not None:
        raise ValueError("give eval_every or eval_at, not both")
    if eval_every is not None:
        k = check_int(eval_every, "eval_every", 1)
        grid = list(range(k, budget_steps + 1, k))
    elif eval_at is not None:
        grid = [check_int(int(g) if isinstance(g, np.integer) else g, "eval_at[i]", 0) for g in eval_at]
        if any(g > budget_steps for g in grid):
            raise ValueError(f"eval_at must lie in [0, budget_steps={budget_steps}], got {list(eval_at)}")
    else:
        grid = [g for g in EVAL_GRID if g < budget_steps]
    return sorted(set(grid) | {budget_steps})
