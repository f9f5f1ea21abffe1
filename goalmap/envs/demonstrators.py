"""Scripted demonstrators: stand-ins for the paper's human demonstrations.

A demonstrator steers towards a sequence of aim points (a jittered waypoint,
then the target) with the arena's own feedback law (its record's
:attr:`~goalmap.envs.Environment.demonstrator`), and adds Gaussian noise to
every action: it is imperfect on purpose, as a person would be. It reads the
simulator's state (heading, joint velocities) to steer, which is fine for a
stand-in for a person. It records its actions, which only the behaviour
cloning baseline may use; the method of the paper sees only the observations.

Every constant here is ours (the book, chapter 1); how imperfect a
demonstrator is lives in :class:`goalmap.envs.DemoConfig`.
"""

from __future__ import annotations

import numpy as np

from goalmap.core.trajectories import Demos, pad_after_end
from goalmap.envs import DemoConfig, Environment

__all__ = ["DemoConfig", "demonstrate", "demonstrate_one"]


def demonstrate_one(env, act, aims: list[np.ndarray], cfg: DemoConfig, rng, seed: int):
    """One demonstration: observations ``(T + 1, 2)`` and actions ``(T, act_dim)``.

    ``act(env, aim, t)`` is the arena's steering law for this instruction
    (from its record's ``demonstrator``); ``aims`` are the points aimed at in
    turn, the next one once the agent is within ``cfg.switch_radius``.
    """
    obs, _ = env.reset(seed=seed)
    u = env.unwrapped
    observations, actions = [obs], []
    k = 0
    while True:
        a = np.asarray(act(u, aims[k], len(actions)))
        a = np.clip(a + rng.normal(0.0, cfg.action_noise, size=a.shape), -1.0, 1.0)
        obs, _, terminated, truncated, _ = env.step(a.astype(np.float32))
        observations.append(obs)
        actions.append(a.astype(np.float32))
        if k < len(aims) - 1 and np.linalg.norm(obs - aims[k]) <= cfg.switch_radius:
            k += 1
        if terminated or truncated:
            break
    return np.asarray(observations, dtype=np.float32), np.asarray(actions, dtype=np.float32)


def demonstrate(environment: Environment, env, kind: str, instructions, cfg: DemoConfig, rng,
                *, max_steps: int, act_dim: int) -> Demos:
    """Demonstrations of ``instructions``, a list of ``(index, waypoint or None, target)``.

    ``env`` is a Gymnasium environment of the arena ``environment`` for tasks
    of ``kind``; every random draw comes from ``rng``, in row order.
    """
    n, T = len(instructions), max_steps
    obs = np.zeros((n, T + 1, 2), np.float32)
    actions = np.zeros((n, T, act_dim), np.float32)
    lengths = np.zeros(n, np.int64)
    idx = np.array([k for k, _, _ in instructions], dtype=np.int64)
    for row, (_, way, tgt) in enumerate(instructions):
        aims = [tgt + rng.uniform(-cfg.target_jitter, cfg.target_jitter, 2)]
        if way is not None:
            aims.insert(0, way + rng.uniform(-cfg.waypoint_jitter, cfg.waypoint_jitter, 2))
        act = environment.demonstrator(env.unwrapped, kind, way, tgt)
        o, a = demonstrate_one(env, act, aims, cfg, rng, seed=int(rng.integers(2**31)))
        L = len(a)
        obs[row, : L + 1], actions[row, :L], lengths[row] = o, a, L
    pad_after_end(obs, lengths)
    return Demos(obs, lengths, idx, actions)
