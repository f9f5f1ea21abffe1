"""Write the quick-profile curves of every run of the paper's four experiments, for this CPU model.

Bit for bit holds on one CPU model, so the file is this CPU's:
``tests/data/quick_curves.json`` for the Intel Xeon the first references were
made on, ``tests/data/quick_curves-<model>.json`` for another. Run it only when
a change is *meant* to change the quick curves (a new quick setting, say),
from a committed state, on each CPU model that has a file, and commit the
files with the change; or on a new CPU model, to add its file:

    GOALMAP_PROFILE=quick .venv/bin/python tests/data/make_quick_curves.py
"""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

from goalmap.experiments import execute, load_results_file, plan_runs, run_sweep
from goalmap.experiments.results import cpu_model

EXPERIMENTS = ("data-efficiency", "instruction-swap", "action-swap", "noise-ablation")


def main() -> int:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    curves = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in EXPERIMENTS:
            runs = plan_runs(name, "quick")
            run_sweep(runs, execute, results_dir=Path(tmp), jobs=2, progress=True)
            for r in runs:
                rec = load_results_file(r.path(Path(tmp)))
                curves[f"{rec['experiment']}/{rec['task']}/{rec['method']}/s{rec['seed']}"] = rec["curve"]
    cpu = cpu_model()
    out = {"cpu": cpu, "curves": dict(sorted(curves.items())),
           "what": f"quick-profile curves of every run of the four experiments, made by goalmap at commit {commit} "
                   f"on {cpu}; tests/test_regression.py checks that the code gives the same curves, bit for bit, "
                   "on a CPU of that model"}
    slug = "-".join(w for w in "".join(c if c.isalnum() else " " for c in cpu.lower()).split())
    name = "quick_curves.json" if cpu == "Intel(R) Xeon(R) Processor" else f"quick_curves-{slug}.json"
    path = Path(__file__).with_name(name)
    path.write_text(json.dumps(out, indent=0, sort_keys=True))
    print(f"{len(curves)} curves written to {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
