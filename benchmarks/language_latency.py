"""Latency from a typed English sentence to a policy, once the models are loaded.

On ``masspoint-goal`` (English instructions, MiniLM, the default instruction
projection), after the sentence encoder is loaded and the follower fitted on
a 10,000-step buffer: the time to encode one sentence (afresh, no cache:
``TaskLanguage.encode(..., cache=False)``, MiniLM then the projection) and to
map its code to a policy (``InstructionFollower.policy_for``, by CEM then the
nearest buffer goal, and by enumeration over the buffer).

Baseline, in the same process: a one-hot follower fitted on the same buffer
and demonstrations, mapping one one-hot code to a policy with the same
search; the ratio is what English adds. Printed: median wall time of
``--repeats`` runs (after a warm-up), the ratio, and whether encoding and
mapping stay under our target of 50 ms.

    python benchmarks/language_latency.py [--repeats 30] [--budget-steps 10000]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")


from follow_latency import timed  # noqa: E402  (the same median of repeated calls; benchmarks/ is on the path)

from goalmap.experiments.catalog.language import english_task  # noqa: E402
from goalmap.method.distance import DistanceConfig  # noqa: E402
from goalmap.method.exploration import explore  # noqa: E402
from goalmap.method.follower import FollowerConfig, InstructionFollower  # noqa: E402
from goalmap.tasks import make_task  # noqa: E402

SENTENCE = "go to the top left target"
TARGET_MS = 50.0


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--budget-steps", type=int, default=10_000)
    parser.add_argument("--sentence", default=SENTENCE)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    onehot = make_task("masspoint-goal")
    task = english_task("masspoint-goal", 0)  # loads MiniLM and fits the projection
    t_load = time.perf_counter() - t0
    buffer = explore(onehot, args.budget_steps, seed=0)
    demos = onehot.demonstrate(5, seed=0)
    config = FollowerConfig(distance=DistanceConfig(epochs=10))  # latency does not depend on training
    ours = InstructionFollower(config).fit(task, buffer, task.language.label_demos(demos, per_demo=16), seed=0)
    base = InstructionFollower(config).fit(onehot, buffer, demos, seed=0)
    print(f"# masspoint-goal: encoder loaded and projection fitted in {t_load:.1f} s; {len(buffer)} buffer entries; "
          f"sentence {args.sentence!r}; median of {args.repeats}")
    language = task.language
    encode = timed(lambda: language.encode([args.sentence], cache=False), args.repeats)
    embed = timed(lambda: language.embed([args.sentence], cache=False), args.repeats)
    code = language.encode([args.sentence], cache=False)
    print(f"{'step':44} {'ours':>9} {'baseline':>9} {'ratio':>7}")
    print(f"{'encode one sentence (MiniLM + projection)':44} {encode * 1e3:7.2f}ms {'':>9} {'':>7}")
    print(f"{'  of which the projection':44} {max(encode - embed, 0) * 1e3:7.2f}ms {'':>9} {'':>7}")
    verdicts = []
    for search in ("cem", "enumerate"):
        mapped = timed(lambda: ours.policy_for(code, search=search), args.repeats)
        reference = timed(lambda: base.policy_for(onehot.instructions[1:2], search=search), args.repeats)
        total = timed(lambda: ours.policy_for(language.encode([args.sentence], cache=False), search=search),
                      args.repeats)
        print(f"{'map the code to a policy (' + search + ')':44} {mapped * 1e3:7.2f}ms {reference * 1e3:7.2f}ms "
              f"{mapped / reference:6.2f}x")
        print(f"{'sentence to policy (' + search + ')':44} {total * 1e3:7.2f}ms {reference * 1e3:7.2f}ms "
              f"{total / reference:6.2f}x")
        verdicts.append((search, total))
    for search, total in verdicts:
        print(f"sentence to policy by {search}: {total * 1e3:.1f} ms, "
              f"{'under' if total * 1e3 < TARGET_MS else 'NOT under'} {TARGET_MS:.0f} ms")


if __name__ == "__main__":
    main()
