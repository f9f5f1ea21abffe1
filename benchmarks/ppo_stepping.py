"""PPO's speed-ups, against one Gymnasium environment at a time and Stable-Baselines3's policy (the baseline).

For each task, trains PPO with the settings experiments E1 to E3 use
(:func:`goalmap.experiments.catalog.definitions.ppo_settings`) for ``--steps`` steps,
in turn in three ways, in this process and with one torch thread:

- inside :func:`goalmap.baselines.ppo.reference_stepping` (``DummyVecEnv`` of
  ``InstructionEnv``, checked distributions, Stable-Baselines3's policy
  functions and Adam loop): the baseline;
- with the environments stepped as one
  (:class:`goalmap.baselines.vec_env.InstructionVecEnv`, unchecked
  distributions) but Stable-Baselines3's policy functions
  (:func:`goalmap.baselines.lean.sb3_policy`);
- the library's default: that, and the lean policy
  (:func:`goalmap.baselines.lean.lean_policy`).

Prints the fastest repeat of each, their ratios to the baseline, and whether
the three runs trained the same parameters bit for bit (they must: the
speed-ups change no result).

    python benchmarks/ppo_stepping.py [--steps 8192] [--repeats 2] [--task masspoint-goal ...]
"""

from __future__ import annotations

import argparse
import time
from contextlib import nullcontext

import torch

import goalmap
from goalmap.baselines import ppo
from goalmap.baselines.lean import sb3_policy
from goalmap.core.tables import text_table
from goalmap.experiments.catalog.definitions import ppo_settings

MODES = ("baseline", "stepped as one", "stepped as one, lean policy")


def _run(task, steps, config, mode: str):
    context = {"baseline": ppo.reference_stepping, "stepped as one": sb3_policy}.get(mode, nullcontext)
    t0 = time.perf_counter()
    with context():
        model = ppo.train(task, steps, seed=1, config=config)
    params = torch.cat([p.detach().flatten() for p in model.model.policy.parameters()])
    return time.perf_counter() - t0, params


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=8192, help="PPO steps per measurement")
    p.add_argument("--repeats", type=int, default=2, help="repeats of each (fastest kept)")
    p.add_argument("--task", nargs="+", default=list(goalmap.TASK_NAMES))
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    rows = []
    for name in args.task:
        task = goalmap.make_task(name)
        config = ppo_settings(task)
        ppo.train(task, config.n_steps, seed=0, config=config)  # warm-up: first-use imports and allocations
        times = {m: [] for m in MODES}
        params = {}
        for _ in range(args.repeats):
            for mode in MODES:  # interleaved, so that a busy spell hits all alike
                dt, params[mode] = _run(task, args.steps, config, mode)
                times[mode].append(dt)
        best = {m: min(times[m]) for m in MODES}
        same = all(torch.equal(params[m], params["baseline"]) for m in MODES)
        rows.append([name, f"{args.steps / best['baseline']:.0f}",
                     *(f"{args.steps / best[m]:.0f} ({best['baseline'] / best[m]:.2f}x)" for m in MODES[1:]),
                     "yes" if same else "NO"])
        print(f"{name}: done", flush=True)
    print(text_table(["task", "steps/s, baseline", "steps/s, stepped as one", "steps/s, and the lean policy",
                      "same parameters"], rows))


if __name__ == "__main__":
    main()
