"""Check the built book: every chapter that draws a figure shows it as an image.

A matplotlib figure a notebook fails to render shows up in the HTML as the
text ``<Figure size ...>``; this catches that, and a chapter with no image.
"""

import re
import sys
from pathlib import Path

from goalmap.experiments import experiment_names, get_experiment

HTML = Path("_build/html")
PAGES = {  # page -> the least number of images it must show
    "notebooks/01_environments.html": 3,
    "notebooks/02_goal_exploration.html": 2,
    "notebooks/03_encoders_and_distance.html": 1,
    "notebooks/04_following_instructions.html": 1,
    "notebooks/05_baselines.html": 1,
    **{f"{get_experiment(name).chapter}.html": 1 for name in experiment_names()},  # one figure each
    "book/reproduction.html": 1,
}

failed = []
for page, least in PAGES.items():
    path = HTML / page
    if not path.exists():
        failed.append(f"{page}: missing")
        continue
    html = path.read_text(encoding="utf-8")
    images = len(re.findall(r"<img\b", html))
    unrendered = re.findall(r"&lt;Figure size [^&]*&gt;", html)
    if images < least:
        failed.append(f"{page}: {images} images, expected at least {least}")
    if unrendered:
        failed.append(f"{page}: {len(unrendered)} figures shown as text ({unrendered[0]})")
    print(f"{page}: {images} images")
if failed:
    print("\n".join(["book check failed:", *failed]), file=sys.stderr)
    sys.exit(1)
print("book check passed")
