"""The catalogue of experiments: one module per experiment, each registering its record.

The paper's four (E1-E4) are in :mod:`~goalmap.experiments.catalog.definitions`; ours beyond
the paper each have their own module. Importing this package registers them all.
"""

from goalmap.experiments.catalog import (
    cheap_follower,  # noqa: F401  (registers C1, ours)
    cheap_ppo,  # noqa: F401  (registers C2, ours)
    definitions,  # noqa: F401  (registers the paper's four experiments)
    demo_efficiency,  # noqa: F401  (registers D1, ours)
    language,  # noqa: F401  (registers L1, ours)
    maze,  # noqa: F401  (registers M1, ours)
    other_layout,  # noqa: F401  (registers T2, ours)
    ppo_tuning,  # noqa: F401  (registers P1, ours)
    trajectory_goals,  # noqa: F401  (registers T1, ours)
)
