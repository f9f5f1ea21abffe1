"""MassPoint (paper section 4.1.1): its scripted demonstrator, its drawing, its batched stepper and its
record, :data:`MASSPOINT`; the physics and the Gymnasium environments are in :mod:`~goalmap.envs.masspoint.env`.
"""

from __future__ import annotations

import numpy as np

from goalmap.envs.base import Budgets, DemoConfig, Environment, register_environment
from goalmap.envs.layouts import MASSPOINT_TARGETS, MASSPOINT_WAYPOINTS
from goalmap.envs.masspoint.env import (  # noqa: F401  (the environment's public names, re-exported)
    MassPointConfig,
    MassPointGoalEnv,
    MassPointTrajEnv,
    config_from_kwargs,
    rollout,
    start_states,
    step,
)

# -- the demonstrator ---------------------------------------------------------------------

def _wrap(angle):
    return (angle + np.pi) % (2 * np.pi) - np.pi


def demo_action(env, aim: np.ndarray) -> np.ndarray:
    """Turn towards ``aim``: the heading error in units of ``theta_max`` (ours).

    In the ``"alt"`` action space, also full speed far away and slower when close.
    """
    pos = env._pos[0]
    desired = np.arctan2(aim[1] - pos[1], aim[0] - pos[0])
    turn = np.clip(_wrap(desired - env._heading[0]) / env.cfg.theta_max, -1.0, 1.0)
    if env.cfg.action_space == "alt":
        # full speed far away, slower when close (speed setting in [-1, 1])
        speed = np.clip(4.0 * np.linalg.norm(aim - pos) - 1.0, -1.0, 1.0)
        return np.array([turn, speed])
    return np.array([turn])


def demonstrator(env, kind: str, waypoint, target):
    """MassPoint's demonstrator for one instruction: steer towards each aim point in turn."""
    return lambda env, aim, t: demo_action(env, aim)


# -- drawing ------------------------------------------------------------------------------

def draw(ax, cfg: MassPointConfig):
    """The walled square and the start with its heading; returns the start position."""
    from matplotlib import patches

    from goalmap.envs.drawing import ARENA_COLORS

    a = cfg.half_width
    ax.add_patch(patches.Rectangle((-a, -a), 2 * a, 2 * a, fill=False, lw=2.5,
                                   ec=ARENA_COLORS["wall"], gid="wall", zorder=1))
    start = np.asarray(cfg.start, dtype=np.float64)
    heading = np.array([np.cos(cfg.start_heading), np.sin(cfg.start_heading)])
    ax.annotate("", xy=start + 0.16 * heading, xytext=start, zorder=4,
                arrowprops=dict(arrowstyle="->", color=ARENA_COLORS["start"], lw=1.2))
    return start


class MassPointStepper:
    """``n`` MassPoint episodes stepped together, as ``n`` :class:`MassPointGoalEnv` step them (no start
    noise): the record's :attr:`~goalmap.envs.Environment.stepper`."""

    def __init__(self, cfg: MassPointConfig, targets, n: int):
        if cfg.start_noise > 0:
            raise ValueError("the batched stepper has no start noise (start_noise must be 0)")
        self.cfg, self.targets = cfg, np.asarray(targets, dtype=np.float64)
        self.pos, self.heading = start_states(cfg, n, None)

    def reset(self, rows) -> np.ndarray:
        pos, heading = start_states(self.cfg, len(rows), None)
        self.pos[rows], self.heading[rows] = pos, heading
        return self.pos[rows].astype(np.float32)

    def step(self, actions: np.ndarray):
        self.pos, self.heading, hit_wall, touched = step(self.cfg, self.targets, self.pos, self.heading, actions)
        return self.pos.astype(np.float32), hit_wall | touched


# -- the record ---------------------------------------------------------------------------

def batch_rollout(cfg, targets, policy, params, rng=None):
    """:func:`rollout`, in the signature of :attr:`goalmap.envs.Environment.rollout`."""
    return rollout(cfg, targets, policy, params, rng)


MASSPOINT = register_environment(Environment(
    name="masspoint",
    env_ids={"goal": "goalmap/MassPointGoal-v0", "traj": "goalmap/MassPointTraj-v0"},
    entry_points={"goal": "goalmap.envs.masspoint:MassPointGoalEnv", "traj": "goalmap.envs.masspoint:MassPointTrajEnv"},
    half_width=MassPointConfig().half_width,
    start=MassPointConfig().start,
    touch_radius=MassPointConfig().r_touch,
    default_targets=MASSPOINT_TARGETS,
    default_waypoints=MASSPOINT_WAYPOINTS,
    success_threshold=0.1,
    obs_scale=1.0,
    rollout=batch_rollout,
    demonstrator=demonstrator,
    demo_config=DemoConfig(action_noise=0.1, waypoint_jitter=0.03, switch_radius=0.05),
    draw=draw,
    ticks=(-1, 0, 1),
    margin=0.08,
    budgets={
        "quick": Budgets(explore_steps={"goal": 5_000, "traj": 5_000}, curve_steps=20_000, ppo_steps=5_000),
        "full": Budgets(explore_steps={"goal": 10_000, "traj": 50_000}, curve_steps=100_000,
                        ppo_steps=100_000),
    },
    ppo={"source": "Stable-Baselines3 PPO defaults"},
    alt_action_space={"action": "(turn, speed)", "speed": "in [0.5 v, 1.5 v]"},
    description="a point that moves forward at a fixed speed and turns (2-D, walls, 50 steps)",
    stepper=MassPointStepper,
))
"""MassPoint's record (registered on import)."""
