"""Throughput of the Goal Exploration Process against the bare batched rollout.

Two measurements, printed as ratios against a baseline run in the same process:

1. **Nearest-goal search** on a 100k-entry buffer (2-D and 4-D goals), one
   GEP round of ``batch_size`` queries: a KD-tree rebuilt every round, a
   KD-tree query alone, NumPy brute force, ``torch.cdist`` brute force, and
   :meth:`goalmap.method.buffer.Buffer.nearest` (KD-trees over blocks of sizes in
   powers of two plus an exact scan of the newest entries), on a full buffer
   and amortised over a buffer that grows from half to full, tree rebuilds
   and ``add`` included.
2. **The explore loop** (rollouts plus buffer updates plus nearest-goal
   search) in environment steps per second, against the bare batched rollout
   of random controllers in rounds of the same size, for both arenas, at
   budgets of 10k and 200k steps. The ratio is the share of the bare
   throughput the loop keeps; the target is at least 0.5 at 200k.

Run: ``python benchmarks/gep_throughput.py [--repeats N]``.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import torch  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

import goalmap  # noqa: E402
from goalmap.method.buffer import Buffer  # noqa: E402
from goalmap.method.exploration import GEPConfig, explore  # noqa: E402


def best_of(fn, repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls of ``fn`` (seconds)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def random_buffer(n: int, goal_dim: int, seed: int = 0) -> Buffer:
    """A buffer of ``n`` entries with uniform random goals (tiny params and obs)."""
    rng = np.random.default_rng(seed)
    goals = rng.uniform(-1, 1, (n, goal_dim))
    return Buffer("benchmark", goals, np.zeros((n, 1)), np.zeros((n, 2, 2), np.float32),
                  np.ones(n, np.int64), n)


def bench_search(n: int, batch: int, repeats: int) -> None:
    print(f"\n## Nearest-goal search: buffer of {n} entries, {batch} queries per round")
    print("(baseline: NumPy brute force; ratio = baseline time / method time, > 1 is faster)")
    torch.set_num_threads(1)
    for goal_dim in (2, 4):
        buf = random_buffer(n, goal_dim)
        goals = buf.goals.copy()
        q = np.random.default_rng(1).uniform(-1, 1, (batch, goal_dim))
        tg, tq = torch.from_numpy(goals), torch.from_numpy(q)
        tree = cKDTree(goals)

        def numpy_brute():
            return np.argmin(((q[:, None, :] - goals[None]) ** 2).sum(-1), axis=1)

        def torch_cdist():
            return torch.cdist(tq, tg).argmin(dim=1)

        buf.nearest(q)  # builds the buffer's tree once

        # the buffer's own scheme, amortised: grow a buffer from n/2 to n in rounds of `batch`
        grow = random_buffer(n // 2, goal_dim, seed=2)
        extra = np.random.default_rng(3).uniform(-1, 1, (n - n // 2, goal_dim))
        traj1 = goalmap.Trajectories(np.zeros((batch, 2, 2), np.float32), np.ones(batch, np.int64))
        rounds = len(extra) // batch

        def buffer_growing():
            for r in range(rounds):
                grow.nearest(q)
                grow.add(extra[r * batch:(r + 1) * batch], np.zeros((batch, 1)), traj1)

        t_grow = best_of(buffer_growing, 1) / rounds
        assert np.array_equal(numpy_brute(), buf.nearest(q)[1][:, 0])
        assert np.array_equal(torch_cdist().numpy(), numpy_brute())
        rows = {
            "numpy brute force": best_of(numpy_brute, repeats),
            "torch.cdist + argmin": best_of(torch_cdist, repeats),
            "cKDTree rebuilt + query": best_of(lambda: cKDTree(goals).query(q, k=1), repeats),
            "cKDTree query only": best_of(lambda: tree.query(q, k=1), repeats),
            "Buffer.nearest (static)": best_of(lambda: buf.nearest(q), repeats),
            "Buffer.nearest (growing, amortised, incl. add)": t_grow,
        }
        base = rows["numpy brute force"]
        print(f"goal_dim={goal_dim}")
        for name, t in rows.items():
            print(f"  {name:48s} {t * 1e3:9.3f} ms/round   ratio {base / t:8.1f}")


def bare_rollout(task, budget: int, batch: int, seed: int = 0) -> tuple[int, float]:
    """Random controllers in rounds of ``batch`` until ``budget`` steps; (steps, seconds in rollout)."""
    rng = np.random.default_rng(seed)
    steps, spent = 0, 0.0
    while steps < budget:
        params = task.policy.sample(batch, rng)
        t0 = time.perf_counter()
        traj = task.rollout(params)
        spent += time.perf_counter() - t0
        steps += traj.steps
    return steps, spent


def bench_loop(budgets, repeats: int) -> None:
    cfg = GEPConfig()
    print(f"\n## explore loop vs bare batched rollout (batch_size={cfg.batch_size}, n_bootstrap={cfg.n_bootstrap})")
    print("(baseline: bare task.rollout of U[-1, 1] controllers in rounds of the same size;"
          " ratio = loop steps/s / baseline steps/s)")
    for name in ("masspoint-goal", "reacher-goal"):
        task = goalmap.make_task(name)
        task.rollout(task.policy.sample(cfg.batch_size, np.random.default_rng(0)))  # warm up
        for budget in budgets:
            r = max(1, repeats if budget <= 20_000 else repeats // 2)
            bare_rates, loop_rates, shares = [], [], []
            for rep in range(r):
                steps, t_bare = bare_rollout(task, budget, cfg.batch_size, seed=rep)
                bare_rates.append(steps / t_bare)
                # time the loop, and the share of it spent inside task.rollout
                inner = {"t": 0.0}
                rollout = task.rollout

                def timed(params, **kw):
                    t0 = time.perf_counter()
                    out = rollout(params, **kw)
                    inner["t"] += time.perf_counter() - t0
                    return out

                task.rollout = timed
                t0 = time.perf_counter()
                buf = explore(task, budget, seed=rep)
                t_loop = time.perf_counter() - t0
                del task.rollout
                loop_rates.append(buf.steps / t_loop)
                shares.append(inner["t"] / t_loop)
            bare, loop = max(bare_rates), max(loop_rates)
            print(f"{name:15s} budget {budget:7d}: bare {bare:11,.0f} steps/s   explore {loop:11,.0f} steps/s"
                  f"   ratio {loop / bare:5.2f}   (rollout share of the loop {max(shares):.2f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="repetitions; the best time is kept")
    parser.add_argument("--entries", type=int, default=100_000, help="buffer size of the search benchmark")
    args = parser.parse_args()
    bench_search(args.entries, GEPConfig().batch_size, args.repeats)
    bench_loop((10_000, 200_000), args.repeats)


if __name__ == "__main__":
    main()
