"""Reacher: Gymnasium's two-link MuJoCo arm, observed through its fingertip.

The paper's MuJoCo reacher (section 4.1.1): the arm starts pointing to the
right, two torques drive its joints, it observes only its fingertip position
and has at most 15 steps. The model is Gymnasium's own ``reacher.xml``, loaded
from the installed package, with ``frame_skip = 2`` (dt = 0.02 s). The
target body of that file plays no part (five targets of our own replace it).

The environment (one arm, ``mujoco.mj_step``, :mod:`~goalmap.envs.reacher.env`)
and the batched rollout (a population, ``mujoco.rollout`` over a pool of
``MjData``, :mod:`~goalmap.envs.reacher.model`) share the action map
(:func:`controls`) and the forward kinematics (:func:`fingertip`). The
scripted demonstrator is in :mod:`~goalmap.envs.reacher.demonstrator`; this
module draws the arena and holds the record, :data:`REACHER`.
"""

from __future__ import annotations

from functools import lru_cache

import mujoco
import numpy as np

from goalmap.envs.base import Budgets, DemoConfig, Environment, register_environment
from goalmap.envs.layouts import REACHER_TARGETS, REACHER_WAYPOINTS
from goalmap.envs.reacher.demonstrator import PlanConfig, demonstrator, plan_reacher
from goalmap.envs.reacher.demonstrator import settings as demonstrator_settings
from goalmap.envs.reacher.env import ReacherGoalEnv, ReacherTrajEnv
from goalmap.envs.reacher.model import (
    ALT_MAP,
    START_QPOS,
    ReacherConfig,
    ReacherPool,
    controls,
    fingertip,
    link_lengths,
    load_model,
    reacher_xml_path,
    targets_touched,
)


@lru_cache(maxsize=1)
def pool() -> ReacherPool:
    """The process's pool of ``MjData`` for batched rollouts (made on first use)."""
    return ReacherPool()


def batch_rollout(cfg, targets, policy, params, rng=None):
    """A population of controllers at once (:meth:`ReacherPool.rollout`)."""
    return pool().rollout(cfg, targets, policy, params, rng)


class ReacherStepper:
    """``n`` arms stepped together through the pool (:meth:`ReacherPool.step`), as ``n``
    :class:`ReacherGoalEnv` step them (no start noise): the record's
    :attr:`~goalmap.envs.Environment.stepper`."""

    def __init__(self, cfg: ReacherConfig, targets, n: int):
        if cfg.start_noise > 0:
            raise ValueError("the batched stepper has no start noise (start_noise must be 0)")
        self.cfg, self.targets, self.pool = cfg, np.asarray(targets, dtype=np.float64), pool()
        self.state = self.pool.start_states(cfg, n, None)
        self._data = mujoco.MjData(self.pool.model)

    def _tip(self, state) -> np.ndarray:
        return fingertip(state[:, self.pool.qpos_slice], self.pool.lengths)

    def reset(self, rows) -> np.ndarray:
        self.state[rows] = self.pool.start_states(self.cfg, len(rows), None)
        return self._tip(self.state[rows]).astype(np.float32)

    def step(self, actions: np.ndarray):
        # row by row in one MjData, as the environment steps (mujoco.rollout's threads cost more for a few rows)
        m, d, spec, ctrl = self.pool.model, self._data, self.pool.spec, controls(self.cfg, actions)
        for i in range(len(self.state)):
            mujoco.mj_setState(m, d, self.state[i], spec)
            d.qacc_warmstart[:] = 0.0
            d.ctrl[:] = ctrl[i]
            mujoco.mj_step(m, d, nstep=self.cfg.frame_skip)
            mujoco.mj_getState(m, d, self.state[i], spec)
        tip = self._tip(self.state)
        _, touched = targets_touched(self.cfg, self.targets, tip)
        return tip.astype(np.float32), touched


def draw(ax, cfg: ReacherConfig):
    """The disc the fingertip can reach, the base and the arm in its start pose; returns the start."""
    from matplotlib import patches

    from goalmap.envs.drawing import ARENA_COLORS

    l1, l2 = link_lengths(load_model())
    ax.add_patch(patches.Circle((0.0, 0.0), l1 + l2, fc=ARENA_COLORS["reach"], ec="0.6",
                                ls="--", lw=0.8, gid="reach", zorder=0))
    elbow = fingertip(START_QPOS, (l1, 0.0))
    start = fingertip(START_QPOS, (l1, l2))
    ax.plot([0.0, elbow[0], start[0]], [0.0, elbow[1], start[1]], "-",
            color=ARENA_COLORS["arm"], lw=3, solid_capstyle="round", zorder=1, gid="arm")
    ax.plot([0.0], [0.0], "o", color=ARENA_COLORS["wall"], ms=7, zorder=2, gid="base")
    return start


_REACH = float(sum(link_lengths(load_model())))

REACHER = register_environment(Environment(
    name="reacher",
    env_ids={"goal": "goalmap/ReacherGoal-v0", "traj": "goalmap/ReacherTraj-v0"},
    entry_points={"goal": "goalmap.envs.reacher:ReacherGoalEnv", "traj": "goalmap.envs.reacher:ReacherTrajEnv"},
    half_width=_REACH,
    start=tuple(fingertip(START_QPOS, link_lengths(load_model())).tolist()),
    touch_radius=ReacherConfig().r_touch,
    default_targets=REACHER_TARGETS,
    default_waypoints=REACHER_WAYPOINTS,
    success_threshold=0.02,
    obs_scale=1.0 / 0.21,
    rollout=batch_rollout,
    demonstrator=demonstrator,
    # the Reacher's arena is about 5 times smaller than MassPoint's. On the trajectory task the arm has
    # 15 steps for two legs, often at full torque, which leaves its feedback no room to correct an
    # action noise of 0.1 (measured: 77% of such demonstrations within the success threshold, 40% on
    # the longest instructions); at 0.05 the demonstrator succeeds on 98 to 100% of them
    demo_config={"goal": DemoConfig(action_noise=0.1, waypoint_jitter=0.006, switch_radius=0.012),
                 "traj": DemoConfig(action_noise=0.05, waypoint_jitter=0.006, switch_radius=0.012)},
    demonstrator_settings=demonstrator_settings(),
    alt_action_space={"ctrl": "ALT_MAP @ action", "ALT_MAP": ALT_MAP.tolist()},
    draw=draw,
    ticks=(-0.2, 0, 0.2),
    margin=0.13,
    disc=True,
    budgets={
        "quick": Budgets(explore_steps={"goal": 5_000, "traj": 5_000}, curve_steps=10_000, ppo_steps=5_000),
        "full": Budgets(explore_steps={"goal": 20_000, "traj": 50_000}, curve_steps=50_000, ppo_steps=50_000),
    },
    # rl-baselines3-zoo's tuned Reacher-v2 PPO entry (Raffin, 2020)
    ppo=dict(source="rl-baselines3-zoo hyperparams/ppo.yml, Reacher-v2", n_steps=512, batch_size=32, n_epochs=5,
             learning_rate=0.000104019, gamma=0.9, gae_lambda=1.0, clip_range=0.3, ent_coef=7.52585e-08,
             vf_coef=0.950368, max_grad_norm=0.9, normalize_obs=True, normalize_reward=True),
    description="Gymnasium's two-link MuJoCo arm, observed through its fingertip (15 steps)",
    stepper=ReacherStepper,
))
"""Reacher's record (registered on import)."""

__all__ = ["ALT_MAP", "REACHER", "START_QPOS", "PlanConfig", "ReacherConfig", "ReacherGoalEnv", "ReacherPool",
           "ReacherTrajEnv", "batch_rollout", "controls", "demonstrator", "draw", "fingertip", "link_lengths",
           "load_model", "plan_reacher", "pool", "reacher_xml_path", "targets_touched"]
