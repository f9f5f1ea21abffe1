"""The follower's fits in the experiments: the profile's settings, and the cheaper fits experiment C1 kept.

:func:`follower_config` is the follower's settings on a profile (the full
profile: :class:`~goalmap.method.follower.FollowerConfig`'s defaults; the quick
one: shorter fits). :data:`VARIANTS` are experiment C1's cheaper fits
(:mod:`goalmap.experiments.catalog.cheap_follower`, chapter 6) and :data:`PICKS` the
ones its rule kept, task by task: on the full profile, Experiment 1 fits
ours along its budget grid with them (:func:`grid_fits`).
"""

from __future__ import annotations

from dataclasses import replace


def follower_config(profile: str, **fields):
    """The follower's settings on ``profile``: its encoders' and ``Dist_phi``'s (shorter fits on ``quick``).

    On the full profile they are :class:`~goalmap.method.follower.FollowerConfig`'s defaults; ``fields`` set others.
    """
    from goalmap.method.distance import DistanceConfig
    from goalmap.method.follower import FollowerConfig
    from goalmap.tasks.profiles import get_profile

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


def _with_fields(base, distance: dict, autoencoder: dict):
    """``base`` (a ``FollowerConfig``) with those ``DistanceConfig`` and ``AutoencoderConfig`` fields set."""
    encoders = {**base.encoders, "gru-autoencoder": {**base.encoders.get("gru-autoencoder", {}), **autoencoder}}
    return replace(base, distance=replace(base.distance, **distance), encoders=encoders)


def variant_config(method: str, profile: str):
    """The follower's settings of variant ``method`` on ``profile``."""
    _, distance, autoencoder, _ = VARIANTS[method]
    return _with_fields(base_follower_config(method, profile), distance, autoencoder)


#: C1's picks on the full profile: per task, the variant from the defaults that E1 fits ours with
#: along its grid, by :func:`goalmap.experiments.catalog.cheap_follower.pick_variants` on C1's committed runs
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


_TRAJECTORY_TASKS = ("masspoint-traj", "reacher-traj")

#: Cheaper fits tried in experiments besides E1 on the full profile, per experiment and task:
#: ``(Dist_phi fields, autoencoder fields)``, the settings changed from the profile's (no warm starts). Only on the trajectory tasks, where the fits are most of a run's time;
#: the goal tasks keep the full fits, as C1 saw the shorter ``Dist_phi`` fits move E1's masspoint-goal curve.
#:
#: - D1 fits each number of demonstrations on its own buffer, so there is no earlier fit of the same buffer
#:   to warm-start from: C1's shorter fits alone (``ours-default-short``'s settings).
#: - E4 keeps the full fits everywhere. C1's pick moved its curves at two noise levels (chapter 6), and the
#:   autoencoder's part of it alone (warm starts, with or without the shorter patience; ``Dist_phi`` in
#:   full) was not cheaper by more than about a tenth on masspoint-traj, where its fits cost most.
CANDIDATE_FITS = {
    "demo-efficiency": {task: _SHORT for task in _TRAJECTORY_TASKS},
}

#: The tasks on which each experiment fits ours with its :data:`CANDIDATE_FITS`: where runs with them kept
#: every point of the committed curves (every number of demonstrations of D1)
#: within the seeds' 95% interval of the full fits' runs, or below it (:func:`compare_fits` on the committed
#: runs; ``tests/test_cost.py`` and chapter 6 check it). Elsewhere the full fits stay.
KEPT_FITS = {"demo-efficiency": ("masspoint-traj",)}


def experiment_fits(experiment: str, task_name: str, profile: str, *, candidate: bool = False):
    """The follower's settings ``experiment`` fits ours with on ``task_name`` (:data:`KEPT_FITS`), or ``None``
    (the profile's); ``candidate``: the fits tried there (:data:`CANDIDATE_FITS`), kept or not."""
    tried = CANDIDATE_FITS.get(experiment, {})
    if profile != "full" or task_name not in tried or not (candidate or task_name in KEPT_FITS.get(experiment, ())):
        return None
    return _with_fields(follower_config(profile), *tried[task_name])


def compare_fits(records: list, experiment: str, profile: str = "full") -> list[dict]:
    """Per (task, method) of ``records`` (``experiment``'s runs, planned or not): the runs with the fits it
    tried (:data:`CANDIDATE_FITS`) against those with the profile's, point by point (curves aligned by index, as
    :func:`~goalmap.experiments.summary.mean_curve` aligns them).

    Rows ``{"task", "method", "n", "n_full", "within"`` (at every point the cheaper fits' mean is at most
    the upper end of the full fits' 95% interval), ``"worst"`` (that point: ``{"x", "mean", "high"}``),
    ``"wall_s", "full_wall_s"}`` (mean wall time per run).
    """
    import json

    import numpy as np

    from goalmap.experiments.summary import mean_curve
    from goalmap.tasks import make_task

    rows = []
    for task_name in sorted({r["task"] for r in records}):
        task = make_task(task_name)
        config = experiment_fits(experiment, task_name, profile, candidate=True)
        if config is None:
            continue
        full = json.loads(json.dumps(follower_config(profile).resolved(task)))
        cheap = json.loads(json.dumps(config.resolved(task)))
        for method in dict.fromkeys(r["method"] for r in records if r["task"] == task_name):
            mine = [r for r in records if r["task"] == task_name and r["method"] == method
                    and r.get("profile") == profile]
            by = {k: [r for r in mine if r.get("settings", {}).get("follower") == v and "warm_start" not in r["settings"]]
                  for k, v in (("short", cheap), ("full", full))}
            if not by["short"] or not by["full"]:
                continue
            new, old = mean_curve(by["short"], interval="t"), mean_curve(by["full"], interval="t")  # its rule: t
            points = [{"x": float(x), "mean": float(m), "high": float(h)}
                      for x, m, h in zip(new["x"], new["mean"], old["high"])]
            rows.append({"task": task_name, "method": method, "n": len(by["short"]), "n_full": len(by["full"]),
                         "within": all(p["mean"] <= p["high"] for p in points),
                         "worst": max(points, key=lambda p: p["mean"] - p["high"]),
                         "wall_s": float(np.mean([r["wall_time_s"] for r in by["short"]])),
                         "full_wall_s": float(np.mean([r["wall_time_s"] for r in by["full"]]))})
    return rows


def compare_fits_markdown(rows: list, x_label: str = "steps") -> str:
    """:func:`compare_fits` rows as Markdown."""
    from goalmap.core.tables import markdown_table

    table = [[r["task"], r["method"], r["n"], f"{r['wall_s']:.0f} s", f"{r['full_wall_s']:.0f} s",
              f"{r['full_wall_s'] / r['wall_s']:.1f}x", "yes" if r["within"] else "no",
              f"{r['worst']['mean']:.3f} vs {r['worst']['high']:.3f} at {r['worst']['x']:,.0f} {x_label}"]
             for r in rows]
    return markdown_table(["task", "method", "seeds", "wall / run", "full fits / run", "faster",
                           "within the interval", "worst point (mean vs the upper end)"], table)


__all__ = ["CANDIDATE_FITS", "KEPT_FITS", "PICKS", "VARIANTS", "base_follower_config", "compare_fits",
           "compare_fits_markdown", "experiment_fits", "follower_config", "grid_fits", "variant_config"]
