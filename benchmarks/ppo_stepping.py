"""PPO's environments stepped as one, against one Gymnasium environment at a time (the baseline).

For each task, trains PPO with the settings experiments E1 to E3 use
(:func:`goalmap.experiments.definitions.ppo_settings`) for ``--steps`` steps,
alternately with the library's default stepping
(:class:`goalmap.baselines.vec_env.InstructionVecEnv`, unchecked
distributions) and inside :func:`goalmap.baselines.ppo.reference_stepping`
(``DummyVecEnv`` of ``InstructionEnv``, checked distributions: the baseline),
in this process and with one torch thread. Prints the fastest repeat of
each, their ratio, and whether the two runs trained the same parameters bit
for bit (they must: the speed-up changes no result).

    python benchmarks/ppo_stepping.py [--steps 8192] [--repeats 2] [--task masspoint-goal ...]
"""

from __future__ import annotations

import argparse
import time

import torch

import goalmap
from goalmap.baselines import ppo
from goalmap.experiments.definitions import ppo_settings
from goalmap.tables import text_table


def _run(task, steps, config, reference: bool):
    t0 = time.perf_counter()
    if reference:
        with ppo.reference_stepping():
            model = ppo.train(task, steps, seed=1, config=config)
    else:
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
        times = {True: [], False: []}
        params = {}
        for _ in range(args.repeats):
            for reference in (True, False):  # interleaved, so that a busy spell hits both alike
                dt, params[reference] = _run(task, args.steps, config, reference)
                times[reference].append(dt)
        ref, fast = min(times[True]), min(times[False])
        rows.append([name, f"{args.steps / ref:.0f}", f"{args.steps / fast:.0f}", f"{ref / fast:.2f}",
                     "yes" if torch.equal(params[True], params[False]) else "NO"])
        print(f"{name}: done", flush=True)
    print(text_table(["task", "steps/s, one env at a time (baseline)", "steps/s, stepped as one",
                      "faster", "same parameters"], rows))


if __name__ == "__main__":
    main()
