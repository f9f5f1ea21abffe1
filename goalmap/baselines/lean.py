"""PPO's policy, evaluated without the layers of objects around its few tensor operations.

At every environment step Stable-Baselines3's ``ActorCriticPolicy.forward``
goes through a features extractor, an ``MlpExtractor``, two ``Sequential``
networks, a ``DiagGaussianDistribution`` and a torch ``Normal`` (whose
``__init__`` broadcasts and checks its arguments) to run a dozen tensor
operations on one observation; at the sizes of PPO's networks here
(two layers of 64 units) that bookkeeping costs more than the operations.
:func:`lean_policy` swaps, for one training, the policy's ``forward`` (the
rollouts) and ``evaluate_actions`` (the updates) for functions that run the
*same* operations in the same order on the same tensors: the linear layers
and their activations, ``mean + eps * std`` with ``eps`` drawn by
``normal_()`` from torch's generator as ``Normal.rsample`` draws it, and the
Gaussian's log-density and entropy written as torch writes them; and Adam
steps all parameters with one call of torch's ``foreach`` operations, which
on the CPU apply the per-tensor update of the default loop to each
parameter in turn (the same arithmetic). So the
actions, values, log-probabilities, gradients and parameters are the ones
Stable-Baselines3 computes, bit for bit (``tests/test_baselines.py``), in
less time (``benchmarks/ppo_stepping.py``).

A policy of another shape (other activations, separate features
extractors, another distribution or optimiser) keeps Stable-Baselines3's
own functions.
"""

from __future__ import annotations

import math
from contextlib import contextmanager

import torch
from gymnasium import spaces
from stable_baselines3.common.distributions import DiagGaussianDistribution
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor
from torch import nn
from torch.nn import functional as F

_HALF_LOG_2PI = math.log(math.sqrt(2 * math.pi))  # as Normal.log_prob writes it
_ENTROPY_CONST = 0.5 + 0.5 * math.log(2 * math.pi)  # as Normal.entropy writes it
_ACTIVATIONS = {nn.Tanh: torch.tanh, nn.ReLU: torch.relu}


def _layers(net: nn.Sequential):
    """``[(weight, bias, activation)]`` of a ``Sequential`` of linear layers each followed by an activation
    of :data:`_ACTIVATIONS`, or ``None`` when it is not one."""
    mods, out = list(net), []
    if len(mods) % 2:
        return None
    for lin, act in zip(mods[0::2], mods[1::2]):
        if type(lin) is not nn.Linear or type(act) not in _ACTIVATIONS:
            return None
        out.append((lin, _ACTIVATIONS[type(act)]))
    return out


def _plan(policy):
    """The policy's layers as :func:`lean_policy` runs them, or ``None`` where it has another shape."""
    if not (policy.share_features_extractor and type(policy.features_extractor) is FlattenExtractor
            and type(policy.action_dist) is DiagGaussianDistribution and type(policy.action_net) is nn.Linear
            and type(policy.value_net) is nn.Linear and type(policy.optimizer) is torch.optim.Adam
            and isinstance(policy.observation_space, spaces.Box) and not is_image_space(policy.observation_space)):
        return None
    pi, vf = _layers(policy.mlp_extractor.policy_net), _layers(policy.mlp_extractor.value_net)
    if pi is None or vf is None:
        return None
    return pi, vf


def _mlp(x, layers):
    for lin, act in layers:
        x = act(F.linear(x, lin.weight, lin.bias))
    return x


def _latents(policy, plan, obs):
    features = torch.flatten(obs.float(), 1)  # preprocess_obs of a Box, then FlattenExtractor
    return _mlp(features, plan[0]), _mlp(features, plan[1])


def _std(policy, mean):
    return torch.ones_like(mean) * policy.log_std.exp()  # DiagGaussianDistribution.proba_distribution


def _log_prob(actions, mean, std):
    """``Normal(mean, std).log_prob(actions)`` summed over the action's dimensions."""
    var = std**2
    log_prob = -((actions - mean) ** 2) / (2 * var) - std.log() - _HALF_LOG_2PI
    return log_prob.sum(dim=1) if log_prob.dim() > 1 else log_prob.sum()


def _forward(policy, plan, obs, deterministic: bool = False):
    latent_pi, latent_vf = _latents(policy, plan, obs)
    values = F.linear(latent_vf, policy.value_net.weight, policy.value_net.bias)
    mean = F.linear(latent_pi, policy.action_net.weight, policy.action_net.bias)
    std = _std(policy, mean)
    if deterministic:
        actions = mean
    else:  # Normal.rsample
        actions = mean + torch.empty(mean.shape, dtype=mean.dtype, device=mean.device).normal_() * std
    log_prob = _log_prob(actions, mean, std)
    return actions.reshape((-1, *policy.action_space.shape)), values, log_prob


def _evaluate_actions(policy, plan, obs, actions):
    latent_pi, latent_vf = _latents(policy, plan, obs)
    mean = F.linear(latent_pi, policy.action_net.weight, policy.action_net.bias)
    std = _std(policy, mean)
    log_prob = _log_prob(actions, mean, std)
    values = F.linear(latent_vf, policy.value_net.weight, policy.value_net.bias)
    entropy = _ENTROPY_CONST + torch.log(std)
    entropy = entropy.sum(dim=1) if entropy.dim() > 1 else entropy.sum()
    return values, log_prob, entropy


_ON = {"on": True}


@contextmanager
def sb3_policy():
    """For the block, PPO trains with Stable-Baselines3's own policy functions and Adam loop (the middle
    column of ``benchmarks/ppo_stepping.py``)."""
    previous = _ON["on"]
    _ON["on"] = False
    try:
        yield
    finally:
        _ON["on"] = previous


@contextmanager
def lean_policy(policy, on: bool = True):
    """For the block, ``policy`` (an ``ActorCriticPolicy``) runs its rollouts and updates through the lean
    functions of this module and steps Adam with ``foreach``, where it has their shape and ``on``; its own
    functions and settings come back after. Yields whether the lean functions are in use."""
    plan = _plan(policy) if on and _ON["on"] else None
    if plan is None:
        yield False
        return
    groups = policy.optimizer.param_groups
    foreach = [g.get("foreach") for g in groups]
    policy.forward = lambda obs, deterministic=False: _forward(policy, plan, obs, deterministic)
    policy.evaluate_actions = lambda obs, actions: _evaluate_actions(policy, plan, obs, actions)
    for g in groups:
        g["foreach"] = True
    try:
        yield True
    finally:
        del policy.forward, policy.evaluate_actions
        for g, f in zip(groups, foreach):
            g["foreach"] = f


__all__ = ["lean_policy", "sb3_policy"]
