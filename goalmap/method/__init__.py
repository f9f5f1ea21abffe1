"""The paper's method: exploration (GEP) into a buffer, the trajectory encoder and ``Dist_phi``, the
cross-entropy method and the goal-space search (GSP), put together by the instruction follower.

Lowest first: :mod:`~goalmap.method.buffer`, :mod:`~goalmap.method.exploration`,
:mod:`~goalmap.method.gsp`, :mod:`~goalmap.method.encoders` (and
:mod:`~goalmap.method.keypoints`), :mod:`~goalmap.method.goal_spaces`,
:mod:`~goalmap.method.distance`, :mod:`~goalmap.method.cem`,
:mod:`~goalmap.method.follower`; :mod:`~goalmap.method.analysis` holds the
references chapter 4 compares the follower with.
"""
