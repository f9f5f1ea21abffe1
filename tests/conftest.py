import os

os.environ.setdefault("MUJOCO_GL", "egl")

from hypothesis import settings  # noqa: E402

# no example database written into the project (the runs are seeded by hypothesis' own derandomisation)
settings.register_profile("goalmap", database=None, derandomize=True)
settings.load_profile("goalmap")
