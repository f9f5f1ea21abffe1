"""The follower's fits in the experiments: the profile's settings, and the cheaper fits experiment C1 kept.

:func:`follower_config` is the follower's settings on a profile (the full
profile: :class:`~goalmap.follower.FollowerConfig`'s defaults; the quick
one: shorter fits). :data:`VARIANTS` are experiment C1's cheaper fits
(:mod:`goalmap.experiments.cheap_follower`, chapter 6) and :data:`PICKS` the
ones its rule kept, task by task: on the full profile, Experiment 1 fits
ours along its budget grid with them (:func:`grid_fits`).
"""

from __future__ import annotations

from dataclasses import replace


def follower_config(profile: str, **fields):
    """The follower's settings on ``profile``: its encoders' and ``Dist_phi``'s (shorter fits on ``quick``).

    On the full profile they are :class:`~goalmap.follower.FollowerConfig`'s defaults; ``fields`` set others.
    """
    from goalmap.distance import DistanceConfig
    from goalmap.follower import FollowerConfig
    from goalmap.profiles import get_profile

    p = get_profile(profile)
    return FollowerConfig(encoders=p.encoders, distance=DistanceConfig(**p.distance), **fields)


_SHORT = ({"batches_per_epoch": 50, "patience": 5}, {"patience": 4})

#: The variants: method name -> (warm start, DistanceConfig fields, autoencoder fields, the settings they
#: start from: ``"paper"``, the task's goal space, CEM and uniform GEP, as E1 ran ours when C1 was first
#: run; ``"default"``, the method's defaults as E1 runs them now, T1's pick on trajectory tasks).
VARIANTS = {
    "ours-warm": (True, {}, {}, "paper"),
    "ours-warm-short": (True, *_SHORT, "paper"),
    "ours-default-warm-short": (True, *_SHORT, "default"),
    "ours-default-short": (False, *_SHORT, "default"),
}


def base_follower_config(method: str, profile: str):
    """The follower's settings variant ``method`` starts from on ``profile``: E1's when C1 first ran (the
    task's goal space and CEM, pinned), or the method's defaults."""
    if VARIANTS[method][3] == "paper":
        return follower_config(profile, goal_space="task", search="cem")
    return follower_config(profile)


def variant_config(method: str, profile: str):
    """The follower's settings of variant ``method`` on ``profile``."""
    _, distance, autoencoder, _ = VARIANTS[method]
    base = base_follower_config(method, profile)
    encoders = {**base.encoders, "gru-autoencoder": {**base.encoders.get("gru-autoencoder", {}), **autoencoder}}
    return replace(base, distance=replace(base.distance, **distance), encoders=encoders)


#: C1's picks on the full profile: per task, the variant from the defaults that E1 fits ours with
#: along its grid, by :func:`goalmap.experiments.cheap_follower.pick_variants` on C1's committed runs
#: (``tests/test_cost.py`` checks it).
PICKS = {task: "ours-default-warm-short" for task in ("masspoint-goal", "masspoint-traj", "reacher-goal",
                                                     "reacher-traj")}


def grid_fits(task_name: str, profile: str):
    """``(config, warm)``: the follower's settings and warm start E1 fits ours with along its grid on
    ``task_name``: C1's pick (:data:`PICKS`) on the full profile, else ``(None, False)`` (the profile's
    settings, each budget fitted from scratch)."""
    method = PICKS.get(task_name) if profile == "full" else None
    if method is None:
        return None, False
    return variant_config(method, profile), VARIANTS[method][0]


__all__ = ["PICKS", "VARIANTS", "base_follower_config", "follower_config", "grid_fits", "variant_config"]
