"""Experiment D1 (ours): ours against demonstrations, on BC's axis.

Experiment E1 puts ours on an axis of *environment* steps (its GEP budget,
with a fixed 5 demonstrations per instruction) and BC on an axis of
*demonstration* steps, so comparing the two curves compares two units. The
paper's own BC claim is about demonstrations ("consumes less human
demonstration data than the IL baseline"). D1 gives ours the same axis as
BC: a fixed exploration budget (E1's largest), and the first ``n``
demonstrations per instruction for every ``n`` of E1's BC grid, the very
demonstrations E1's BC clones (same seed, same nested subsets). Its x value
is the environment steps of those demonstrations, as BC's.

Only ``Dist_phi`` depends on the demonstrations (the trajectory encoder is
fitted on the buffer alone), so one fit serves the grid: the first point
fits the follower, the others retrain ``Dist_phi`` with the same seed,
which gives the same follower a full fit would. On the trajectory tasks the
full profile fits with C1's shorter fits where they kept D1's curve
(:data:`goalmap.experiments.catalog.fits.KEPT_FITS`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from goalmap.experiments.catalog.curves import curve_point, follower, perturbed_ours
from goalmap.experiments.catalog.fits import experiment_fits
from goalmap.experiments.catalog.settings import fits_settings
from goalmap.experiments.registry import Experiment, register_experiment
from goalmap.tasks import make_task


@dataclass(frozen=True)
class DemoEfficiencyConfig:
    """D1: ours' score against the demonstrations it is given."""

    explore_steps: int = 100_000
    """GEP budget, fixed (E1's largest)."""
    demos: tuple = (1, 2, 5, 10, 20)
    """Demonstrations per instruction (E1's BC grid)."""


def run_demo_efficiency(task_name: str, method: str, seed: int, profile: str, cfg: DemoEfficiencyConfig) -> list:
    """Ours on one task: ``Dist_phi`` trained on nested sets of demonstrations, at a fixed GEP budget.

    Where the method explores towards the demonstrations (trajectory tasks,
    :func:`goalmap.method.exploration.explore_for`), each set gets its own buffer, explored towards that set
    only, and its own fit; elsewhere one buffer and encoder serve every set and only ``Dist_phi`` is
    retrained. The last point holds the robust evaluation (:data:`~goalmap.experiments.catalog.definitions.PERTURBED`).
    """
    from goalmap.method.exploration import GEPConfig, explore_for
    from goalmap.method.follower import InstructionFollower

    if method != "ours":
        raise ValueError(f"method must be 'ours', got {method!r}")
    task = make_task(task_name)
    focused = GEPConfig.for_task(task).focus_fraction > 0
    config = experiment_fits("demo-efficiency", task_name, profile)  # C1's shorter fits on trajectory tasks
    top = int(max(cfg.demos))
    demos = task.demonstrate(top, seed)  # as BC's demo curve in E1: the same rows, the same subsets
    rank = np.arange(len(demos)) % top
    ours, out = None, []
    for n in sorted(set(cfg.demos)):
        sub = demos.subset(np.flatnonzero(rank < n))
        if ours is None or focused:
            buffer = explore_for(task, cfg.explore_steps, sub, seed=seed)  # sees only these demonstrations
            ours = follower(profile) if config is None else InstructionFollower(config)
            ours.fit(task, buffer, sub, seed=seed)
        else:
            ours.fit_distance(task, sub, seed=seed)
        out.append(curve_point(sub.steps, ours.evaluate(task, seed=seed), task, demos=n,
                          steps_spent=int(buffer.steps)))
    out[-1]["perturbed"] = perturbed_ours(ours, task, seed)
    return out


DEMO_EFFICIENCY = register_experiment(Experiment(
    name="demo-efficiency", label="D1", title="Demonstration efficiency", paper="ours",
    x_label="demonstration steps (ours: a fixed GEP budget; BC: E1's curve)",
    units={"ours": "demonstration steps"},
    configs={"quick": DemoEfficiencyConfig(explore_steps=2_000, demos=(1, 3)), "full": DemoEfficiencyConfig()},
    methods=("ours",), runner=run_demo_efficiency, chapter="notebooks/06_data_efficiency",
    settings=fits_settings("demo-efficiency"),
))

__all__ = ["DEMO_EFFICIENCY", "DemoEfficiencyConfig", "run_demo_efficiency"]
