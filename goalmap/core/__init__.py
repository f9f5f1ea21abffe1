"""The lowest layer: data types and utilities that know nothing of arenas, tasks or the method.

Trajectories and demonstrations (:mod:`~goalmap.core.trajectories`), the
task metric (:mod:`~goalmap.core.metrics`), policies' parameters
(:mod:`~goalmap.core.policies`), argument checks, atomic files, tables,
threads, timing, the version and the fit cache.
"""
