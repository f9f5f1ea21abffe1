"""Latency from instruction codes to policies, over a 100,000-entry buffer.

For 1 and 1000 instructions, CEM (then the nearest buffer goal) and
enumeration over the buffer, on the goal task (2-D goals) and the trajectory
task (4-D goals) of MassPoint. "1000 (task set)" repeats the task's own
instructions (equal codes are searched once); "1000 (distinct)" draws 1000
different random codes, the worst case.

Baseline, run in the same process: the same searches done plainly, scoring
goals through the torch module of ``Dist_phi``
(``DistanceFunction.torch_forward``, no split first layer, no index), every
code searched (no sharing of equal codes), and every buffer goal scored by
:func:`goalmap.method.gsp.enumerate_policies`. An enumeration baseline that would take
longer than ``--skip-baseline-above`` seconds is estimated from its one-code
time (linear in the codes) and marked ``~``. Printed: median wall time of ``--repeats``
runs and the speed-up over the baseline. Targets: under 10 ms for one
instruction, under 1 s for 1000.

    python benchmarks/follow_latency.py [--entries 100000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import goalmap
from goalmap.method import gsp
from goalmap.method.autoencoder import AutoencoderConfig
from goalmap.method.cem import cem
from goalmap.method.distance import DistanceConfig
from goalmap.method.exploration import GEPConfig, explore
from goalmap.method.follower import FollowerConfig, InstructionFollower


def big_follower(name: str, entries: int, seed: int = 0) -> InstructionFollower:
    """A follower over a buffer of at least ``entries`` GEP entries (large rounds, to fill it fast)."""
    task = goalmap.make_task(name)
    budget = entries * (task.max_steps + 1)
    buffer = explore(task, budget, seed=seed, config=GEPConfig(batch_size=2048))
    while len(buffer) < entries:
        budget *= 2
        buffer = explore(task, budget, seed=seed, config=GEPConfig(batch_size=2048))
    buffer = buffer.head(int(buffer.step_counts[entries - 1]))
    config = FollowerConfig(distance=DistanceConfig(epochs=5),  # latency does not depend on training
                            encoders={"gru-autoencoder": AutoencoderConfig(epochs=1, max_trajectories=2000)})
    return InstructionFollower(config).fit(task, buffer, task.demonstrate(2, seed=seed), seed=seed)


def timed(fn, repeats: int) -> float:
    """Median wall time of ``repeats`` calls (after one warm-up call)."""
    fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def baseline_policy_for(follower: InstructionFollower, codes: np.ndarray, search: str) -> np.ndarray:
    """The same search, scoring through the torch module (no split first layer)."""
    dist = follower.distance
    if search == "cem":
        def objective(X):
            m, n, d = X.shape
            c = np.repeat(codes, n, axis=0)
            return dist.torch_forward(c, X.reshape(m * n, d)).reshape(m, n)

        res = cem(objective, len(codes), dist.bounds, config=follower.config.cem, seed=0)
        return gsp.nearest_policies(follower.buffer, res.goals)[0]

    def score(goals):
        return np.stack([dist.torch_forward(np.repeat(c[None], len(goals), axis=0), goals) for c in codes])

    return gsp.enumerate_policies(follower.buffer, score, chunk_size=follower.config.enumerate_chunk)[0]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--entries", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--tasks", nargs="+", default=["masspoint-goal", "masspoint-traj"])
    parser.add_argument("--skip-baseline-above", type=float, default=30.0,
                        help="estimate (not run) an enumeration baseline expected to take longer (s)")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    print(f"{'task':16} {'search':10} {'instructions':16} {'ours':>10} {'baseline':>10} {'speed-up':>9}")
    for name in args.tasks:
        t0 = time.perf_counter()
        follower = big_follower(name, args.entries)
        task = goalmap.make_task(name)
        print(f"# {name}: {len(follower.buffer)} buffer entries, built and fitted in {time.perf_counter() - t0:.0f} s")
        cases = {
            "1": task.instructions[:1],
            "1000 (task set)": np.resize(task.instructions, (1000, task.code_dim)),
            "1000 (distinct)": rng.normal(size=(1000, task.code_dim)),
        }
        for search in ("cem", "enumerate"):
            for label, codes in cases.items():
                ours = timed(lambda: follower.policy_for(codes, search=search), args.repeats)
                t_base = time.perf_counter()
                baseline_policy_for(follower, codes[:1], search)
                one = time.perf_counter() - t_base
                if search == "enumerate" and one * len(codes) > args.skip_baseline_above:
                    est = one * len(codes)  # the plain enumeration is linear in the codes
                    base_text, ratio = f"~{est:7.0f}s", f"~{est / ours:7.0f}x"
                else:
                    base = timed(lambda: baseline_policy_for(follower, codes, search), max(1, args.repeats // 2))
                    base_text, ratio = f"{base * 1e3:8.1f}ms", f"{base / ours:8.1f}x"
                print(f"{name:16} {search:10} {label:16} {ours * 1e3:8.1f}ms {base_text:>10} {ratio:>9}", flush=True)


if __name__ == "__main__":
    main()
