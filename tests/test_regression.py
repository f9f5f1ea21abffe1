"""The results do not drift: today's code gives the same curves as the code that made the references.

- Every quick-profile run of the four experiments (48 runs) gives, bit for
  bit, the curves of ``tests/data/quick_curves*.json`` made on this CPU model.
  The runs go to the book's cache of live quick results (``results_for``),
  which the experiment chapters then read instead of running them again.
- A few committed full-profile runs, one per experiment (the cheapest of
  ours, or of BC), rerun to the curves committed in ``results/``, where they
  were made on this CPU model.

Bit for bit holds on one CPU model: torch's and NumPy's kernels differ from
one instruction set to another (on an AMD EPYC, 76 of the 96 runs of the
quick profile, when it had two seeds, differ from the Intel Xeon's
references, some by a different pick of the follower), so each reference
names the CPU it was made on and a test whose references were made on
another CPU is skipped, saying so.
"""

import json
from pathlib import Path

import pytest

from goalmap.experiments import PROJECT_ROOT, execute, experiment_names, load_results_file, plan_runs, results_for
from goalmap.experiments.results import cpu_model

CPU = cpu_model()
#: The reference curves of each CPU model (``{"cpu", "what", "curves"}`` files).
REFERENCES = {d["cpu"]: d["curves"] for d in (json.loads(p.read_text())
                                              for p in sorted((Path(__file__).parent / "data").glob("quick_curves*.json")))}

#: One committed full run per experiment: (experiment, task, method, seed).
FULL_RUNS = [
    ("data-efficiency", "reacher-goal", "bc", 4),
    ("instruction-swap", "reacher-goal", "bc", 3),
    ("action-swap", "masspoint-goal", "ours", 2),
    ("noise-ablation", "masspoint-goal", "ours-sigma0.01", 0),
]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["data-efficiency", "instruction-swap", "action-swap", "noise-ablation"])
def test_quick_runs_give_the_reference_curves_bit_for_bit(name):
    assert name in experiment_names()
    if CPU not in REFERENCES:
        pytest.skip(f"the reference curves were made on {sorted(REFERENCES)}, this CPU is {CPU!r}: bit for bit "
                    "holds on one CPU model")
    reference = REFERENCES[CPU]
    records, _ = results_for(name, profile="quick", progress=False)
    assert len(records) == sum(k.startswith(f"{name}/") for k in reference)
    for r in records:
        key = f"{r['experiment']}/{r['task']}/{r['method']}/s{r['seed']}"
        assert r["curve"] == reference[key], key  # the robust evaluation of the last point included


@pytest.mark.slow
@pytest.mark.parametrize("experiment, task, method, seed", FULL_RUNS)
def test_a_committed_full_run_reruns_bit_for_bit(experiment, task, method, seed):
    (run,) = plan_runs(experiment, "full", tasks=[task], methods=[method], seeds=[seed])
    committed = load_results_file(run.path(PROJECT_ROOT / "results"))
    assert committed["config"] == run.config
    if committed["provenance"]["cpu"] != CPU:
        pytest.skip(f"the committed run was made on {committed['provenance']['cpu']!r}, this CPU is {CPU!r}: bit "
                    "for bit holds on one CPU model")
    curve = execute(run)
    assert "perturbed" in curve[-1] and curve == committed["curve"]  # the robust evaluation included
