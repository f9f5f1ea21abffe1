"""Experiment L1 (English instructions on held-out sentences), BC on sentence codes, and ``goalmap follow --say``."""

import json

import numpy as np
import pytest

import goalmap
from goalmap.baselines import bc
from goalmap.baselines.wrapper import rollout_instructions
from goalmap.experiments import get_experiment, plan_runs, read_result
from goalmap.experiments.catalog.definitions import run_data_efficiency
from goalmap.experiments.catalog.language import (
    METHODS,
    QUICK_TASKS,
    LanguageConfig,
    committed_reading_rates,
    english_task,
    evaluate_splits,
    mean_reading_rates,
    pick_encoder,
    reading_rates,
    run_language,
    write_reading_rates,
)
from goalmap.experiments.catalog.language_results import split_table
from goalmap.language import EnglishInstructions, encoders

pytest.importorskip("sentence_transformers", reason="the language extra (pip install -e '.[language]') is missing")

TINY = LanguageConfig(grid=(500,), demos_per_instruction=1, sentences_per_demo=2)


# -- the encoder L1 runs --------------------------------------------------------------------------
def _rates(table):
    return [{"task": t, "encoder": e, "split": "paraphrase", "read": r, "n": 10} for (t, e), r in table.items()]


def test_pick_encoder_takes_an_encoder_only_where_it_reads_better_on_every_task():
    both = _rates({("a", "minilm"): 0.9, ("a", "x"): 0.95, ("b", "minilm"): 0.8, ("b", "x"): 0.85})
    assert pick_encoder(both) == "x"
    one_task_worse = _rates({("a", "minilm"): 0.9, ("a", "x"): 0.99, ("b", "minilm"): 0.8, ("b", "x"): 0.8})
    assert pick_encoder(one_task_worse) == "minilm"  # a tie is not better
    two = _rates({("a", "minilm"): 0.5, ("a", "x"): 0.6, ("a", "y"): 0.7})
    assert pick_encoder(two) == "y"  # the higher mean of those better everywhere
    assert pick_encoder(_rates({("a", "minilm"): 0.5, ("a", "x"): 0.6})
                        + [{"task": "a", "encoder": "x", "split": "train", "read": 0.0, "n": 1}]) == "x"
    with pytest.raises(ValueError, match="rows"):
        pick_encoder(_rates({("a", "x"): 0.6}))


def test_the_committed_reading_rates_are_todays_code_s_and_round_trip(tmp_path):
    # chapter 10 reads the committed rates: a seed of them is what today's code computes
    kept = committed_reading_rates(per_seed=True)
    assert {(r["task"], r["encoder"]) for r in kept} >= {(t, "minilm") for t in QUICK_TASKS}
    assert sorted({r["seed"] for r in kept}) == [0, 1, 2, 3, 4]
    again = reading_rates(["masspoint-goal"], encoders=("minilm",), seeds=[0], per_seed=True)
    assert again == [r for r in kept if (r["task"], r["encoder"], r["seed"]) == ("masspoint-goal", "minilm", 0)]
    assert committed_reading_rates() == mean_reading_rates(kept)
    # written and read back: the per-seed rows exactly, averaged as reading_rates averages them
    path = write_reading_rates(tmp_path, ["masspoint-goal"], encoders=("minilm",), seeds=[0, 1])
    assert committed_reading_rates(tmp_path, per_seed=True) == reading_rates(
        ["masspoint-goal"], encoders=("minilm",), seeds=[0, 1], per_seed=True)
    assert committed_reading_rates(tmp_path) == reading_rates(["masspoint-goal"], encoders=("minilm",), seeds=[0, 1])
    assert json.loads(path.read_text())["provenance"]["git_commit"]
    path.write_text(json.dumps({"format": "something else", "rows": []}))
    with pytest.raises(ValueError, match="not a goalmap.language.reading-rates measurement"):
        committed_reading_rates(tmp_path)
    path.unlink()
    with pytest.raises(FileNotFoundError, match="make language-rates"):
        committed_reading_rates(tmp_path)


@pytest.mark.slow
def test_the_committed_understanding_rates_are_todays_code_s_and_round_trip(tmp_path):
    from goalmap.experiments.catalog import understanding as und

    refusal, relational = und.committed_rates()  # what chapter 10 shows
    assert [r["task"] for r in refusal] == list(goalmap.envs.task_names())
    assert [r["task"] for r in relational] == list(und.GOAL_TASKS)
    # masspoint-goal's rows are what today's code computes from the same 5 draws of sentences
    (again,) = und.refusal_rates(["masspoint-goal"])
    kept = refusal[0]
    assert kept.keys() == again.keys() and isinstance(kept["fpr"], np.ndarray) and isinstance(kept["point"], tuple)
    for key in kept:
        same = np.array_equal(kept[key], again[key]) if key in ("fpr", "tpr") else kept[key] == again[key]
        assert same, key
    assert und.relational_rates(["masspoint-goal"]) == relational[:1]
    # written and read back in the form the functions give, one seed
    path = und.write_rates(tmp_path, ["masspoint-goal"], seeds=[0])
    ref1, rel1 = und.committed_rates(tmp_path)
    assert rel1 == und.relational_rates(["masspoint-goal"], seeds=[0])
    assert np.array_equal(ref1[0]["tpr"], und.refusal_rates(["masspoint-goal"], seeds=[0])[0]["tpr"])
    data = json.loads(path.read_text())
    del data["relational"][0]["grounded"]
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="'relational' must be a list of rows"):
        und.committed_rates(tmp_path)


def test_reading_rates_read_every_held_out_split_and_the_training_sentences_right():
    rows = reading_rates(["masspoint-goal"], encoders=("minilm",), seeds=[0])
    by_split = {r["split"]: r for r in rows}
    assert set(by_split) == {"train", "paraphrase", "new-words"}
    assert by_split["train"]["read"] == 1.0  # the projection is fitted on them
    assert all(0.0 <= r["read"] <= 1.0 and r["n"] > 0 for r in rows)
    from goalmap.experiments.catalog.language import reading_markdown

    table = reading_markdown(rows + [{**r, "encoder": "x", "read": 0.5} for r in rows])
    assert "| task | encoder | paraphrase | new-words |" in table  # no composition column without one
    assert "| `masspoint-goal` | `x` | 50% | 50% |" in table


@pytest.mark.slow
def test_l1_runs_the_encoder_its_rule_picks():
    # the rule on every task's committed reading rates (both encoders, 5 seeds) is applied and asserted
    # where chapter 10 shows it, which nbval runs; here, that the experiment runs the configured encoder
    assert get_experiment("language").config("full").encoder == LanguageConfig().encoder
    assert get_experiment("language").config("quick").encoder == LanguageConfig().encoder
    assert "rates = l1.committed_reading_rates()" in _chapter_source()
    assert "assert picked == l1.LanguageConfig().encoder" in _chapter_source()


def _chapter_source() -> str:
    from goalmap.experiments import PROJECT_ROOT

    return (PROJECT_ROOT / "notebooks" / "10_language.md").read_text()


# -- the record ------------------------------------------------------------------------------
def test_language_is_registered_as_an_extension():
    exp = get_experiment("language")
    assert exp.label == "L1" and exp.paper == "ours" and not exp.in_report
    assert exp.methods == METHODS and exp.chapter == "notebooks/10_language"
    assert exp.task_names("quick") == QUICK_TASKS and len(exp.task_names("full")) == 4
    assert set(exp.config("full").grid) <= set(get_experiment("data-efficiency").config("full").grid)
    assert set(exp.config("quick").grid) <= set(get_experiment("data-efficiency").config("quick").grid)
    assert {r.task for r in plan_runs("language", "quick")} == set(QUICK_TASKS)
    assert len(plan_runs("language", "full")) == 4 * len(METHODS) * 5
    quick_seeds = len(goalmap.get_profile("quick").seeds)
    assert len(plan_runs("language", "quick", tasks=["reacher-traj"])) == len(METHODS) * quick_seeds  # any task


def test_planning_needs_no_encoder(monkeypatch):
    def refuse(name="minilm"):
        raise ImportError("no encoder in this test")

    monkeypatch.setattr(encoders, "load_encoder", refuse)
    monkeypatch.setattr("goalmap.language.sentences.load_encoder", refuse)
    runs = plan_runs("language", "full")
    english = [r for r in runs if "english" in r.method]
    assert english and all(r.settings["english"]["projection"] in ("lda-posterior", "none") for r in english)
    raw = {r.settings["english"]["projection"] for r in runs if r.method == "ours-english-raw"}
    assert raw == {"none"}
    assert len({r.run_id for r in runs}) == len(runs)


def test_run_rejects_an_unknown_method():
    with pytest.raises(ValueError, match="method"):
        run_language("masspoint-goal", "ours", 0, "quick", TINY)


# -- BC on sentence codes ---------------------------------------------------------------------
def test_bc_conditions_on_each_demonstrations_own_code():
    task = english_task("masspoint-goal", 0)
    demos = task.demonstrate(1, seed=0)
    labelled = task.language.label_demos(demos, per_demo=2, seed=0)
    x, y = bc.pairs(task, labelled)
    rows = np.repeat(np.arange(len(labelled)), labelled.lengths)
    np.testing.assert_array_equal(x[:, 2:2 + task.code_dim], labelled.codes[rows])
    x0, _ = bc.pairs(task, demos)  # no codes of their own: the instruction's
    np.testing.assert_array_equal(x0[:, 2:2 + task.code_dim],
                                  task.instructions[np.repeat(demos.instruction_indices, demos.lengths)])
    model = bc.train(task, labelled, seed=0, config=bc.BCConfig(epochs=5))
    scores, traj = model.follow_codes(task, task.instructions, np.arange(task.n_instructions))
    np.testing.assert_array_equal(scores, model.evaluate(task))  # an instruction's own code: the same episode
    codes, idx = task.language.split_codes("paraphrase")
    s, t = model.follow_codes(task, codes, idx)
    assert s.shape == idx.shape and np.isfinite(s).all() and len(t) == len(idx)
    with pytest.raises(ValueError, match="codes"):
        rollout_instructions(task, model.act, idx, codes=codes[:, :2])
    with pytest.raises(ValueError, match="code"):
        from goalmap.baselines.wrapper import InstructionEnv

        InstructionEnv(task).reset(options={"instruction": 0, "code": [np.nan] * task.code_dim})


# -- the runs ----------------------------------------------------------------------------------
def test_evaluate_splits_scores_each_sentence_against_its_instruction():
    task = english_task("masspoint-traj", 0)
    calls = []

    def follow(codes, idx):
        calls.append((codes.shape, idx.copy()))
        return np.where(idx % 2 == 0, 0.0, 1.0)  # even instructions succeed

    out = evaluate_splits(task, follow)
    assert set(out) == {"train", "composition", "paraphrase", "new-words"}
    for split, v in out.items():
        _, idx = task.language.split_codes(split)
        assert v["n"] == len(idx) and v["success"] == pytest.approx(np.mean(idx % 2 == 0))
        assert len(v["scores"]) == len(idx) and 0 <= v["accuracy"] <= 1
    assert out["train"]["accuracy"] == 1.0


def test_runs_are_deterministic():
    for method in ("ours-english", "bc-english"):
        a = run_language("masspoint-goal", method, 1, "quick", TINY)
        b = run_language("masspoint-goal", method, 1, "quick", TINY)
        assert json.dumps(a) == json.dumps(b), method
        assert set(a[-1]["splits"]) == {"train", "paraphrase", "new-words"}
        assert a[-1]["score"] == a[-1]["splits"]["train"]["score"]
        robust = a[-1]["perturbed"]  # the robust evaluation: every held-out paraphrase from perturbed starts
        assert robust["split"] == "paraphrase" and robust["episodes"] == 10
        assert len(robust["scores"]) == a[-1]["splits"]["paraphrase"]["n"] and 0 <= robust["success"] <= 1


def test_the_grounded_run_differs_from_ours_english_only_where_a_relation_names_a_target():
    plain = run_language("masspoint-goal", "ours-english", 1, "quick", TINY)[-1]["splits"]
    grounded = run_language("masspoint-goal", "ours-english-grounded", 1, "quick", TINY)[-1]["splits"]
    task = english_task("masspoint-goal", 1)
    from goalmap.language.relations import parse

    relational = 0
    for split, v in plain.items():
        sentences = [s for s, _ in task.language.split(split)]
        for s, a, b in zip(sentences, v["scores"], grounded[split]["scores"]):
            if parse(s) is None:
                assert a == b, s  # no relation: the same code, the same policy, the same score
            relational += parse(s) is not None
        assert grounded[split]["accuracy"] >= v["accuracy"], split  # relations are read right, or as before
    assert relational >= 1  # the splits hold relational phrasings ("the target furthest to the left")


def test_ours_onehot_is_experiment_1s_follower():
    """The same buffer, demonstrations and fits as E1's ours: the points at L1's budgets are E1's, bit for bit."""
    cfg = get_experiment("language").config("quick")
    e1 = run_data_efficiency("reacher-goal", "ours", 0, "quick", get_experiment("data-efficiency").config("quick"))
    mine = run_language("reacher-goal", "ours-onehot", 0, "quick", cfg)
    by_steps = {p["steps"]: p for p in e1}
    assert [p["steps"] for p in mine] == list(cfg.grid)
    for p in mine:
        assert json.dumps(p, sort_keys=True) == json.dumps(by_steps[p["steps"]], sort_keys=True)


def test_buffer_ceiling_is_the_runs_own_buffers_best_and_bounds_one_hot():
    """The oracle over each run's buffer, explored again: never below what ours with one-hot codes reaches on
    it, and a run whose buffer cannot be explored again (another number of steps spent) is refused."""
    from goalmap.experiments.catalog.language_results import buffer_ceiling

    cfg = LanguageConfig(grid=(500, 1_000), demos_per_instruction=1, sentences_per_demo=2)
    records = [{"experiment": "language", "task": "masspoint-goal", "method": "ours-onehot", "seed": seed,
                "config": {"grid": list(cfg.grid), "demos_per_instruction": 1},
                "curve": run_language("masspoint-goal", "ours-onehot", seed, "quick", cfg)} for seed in (0, 1)]
    ceiling = buffer_ceiling(records)["masspoint-goal"]
    assert sorted(ceiling) == [500, 1_000]
    for b, rate in ceiling.items():
        onehot = np.mean([next(p["success"] for p in r["curve"] if p["steps"] == b) for r in records])
        assert onehot <= rate <= 1.0
    assert buffer_ceiling(records, tasks=["reacher-goal"]) == {}
    records[1]["curve"][0]["steps_spent"] += 1
    with pytest.raises(ValueError, match="not the run's buffer"):
        buffer_ceiling(records)


def test_the_command_runs_the_quick_experiment(tmp_path, capsys):
    from goalmap.cli import main

    status = main(["experiment", "language", "--profile", "quick", "--task", "reacher-goal", "--method",
                   "ours-english", "bc-onehot", "--seeds", "0", "--jobs", "1", "--results", str(tmp_path), "--quiet"])
    assert status == 0
    assert "ours-english" in capsys.readouterr().out
    records = [read_result(p) for p in sorted((tmp_path / "language").glob("*.json"))]
    assert {r["method"] for r in records} == {"ours-english", "bc-onehot"}
    rows = split_table(records)
    ours = {r["split"]: r for r in rows if r["method"] == "ours-english"}
    assert set(ours) == {"train", "paraphrase", "new-words"} and ours["train"]["steps"] == 2_000
    assert ours["paraphrase"]["success_ci"] is None and 0 <= ours["paraphrase"]["success"] <= 1
    assert [r["split"] for r in rows if r["method"] == "bc-onehot"] == ["instructions"]


def test_split_table_intervals():
    def record(seed, method, success):
        splits = {"train": {"success": 1.0, "score": 0.01, "accuracy": 1.0},
                  "paraphrase": {"success": success, "score": 0.1, "accuracy": 0.9}}
        curve = [{"steps": 1000, "score": 0.5, "success": 0.0, "splits": splits},
                 {"steps": 5000, "score": 0.01, "success": 1.0, "splits": splits}]
        return {"task": "masspoint-goal", "method": method, "seed": seed, "curve": curve}

    records = [record(s, "ours-english", v) for s, v in enumerate([0.8, 0.9, 1.0])]
    rows = split_table(records)
    para = next(r for r in rows if r["split"] == "paraphrase")
    assert para["n"] == 3 and para["steps"] == 5000 and para["success"] == pytest.approx(0.9)
    low, high = para["success_ci"]
    half = 4.302653 * 0.1 / np.sqrt(3)  # Student's t, 2 degrees of freedom
    assert low == pytest.approx(0.9 - half, rel=1e-5) and high == 1.0  # cut to what a rate can be
    assert split_table(records, budget=1000)[0]["steps"] == 1000
    assert split_table(records, budget=123) == []


@pytest.mark.slow
def test_quick_profile_every_method_on_a_trajectory_task():
    cfg = get_experiment("language").config("quick")
    for method in ("ours-english",):  # chapter 10 runs every method on it (the quick profile's L1, by nbval)
        curve = run_language("masspoint-traj", method, 0, "quick", cfg)
        assert np.isfinite([p["score"] for p in curve]).all()
        if "english" in method:
            assert set(curve[-1]["splits"]) == {"train", "composition", "paraphrase", "new-words"}


# -- goalmap follow --instruction-set english / --say ----------------------------------------------
def test_cli_trains_saves_and_says(tmp_path, capsys):
    from goalmap.cli import main

    out = tmp_path / "english"
    status = main(["follow", "reacher-goal", "--instruction-set", "english", "--budget-steps", "1000", "--demos", "1",
                   "--save", str(out), "--quiet", "--say", "go to the leftmost target"])
    assert status == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "paraphrase" in text and "new-words" in text and "said: 'go to the leftmost target'" in text
    assert (out / "language.json").is_file() and (out / "follower.json").is_file()
    task = english_task("reacher-goal", 0)
    sentence, k = task.sentence_splits["paraphrase"][0]
    for said, expect in ((sentence, f"meant as: {task.meanings[k]} (from the paraphrase split)"),
                         ("please head for the target furthest to the left", "meant as: reach target 2 (from its "
                                                                              "grammar)")):
        assert main(["follow", "reacher-goal", "--load", str(out), "--say", said]) == 0
        text = capsys.readouterr().out
        assert expect in text and "goal: (" in text and "buffer entry" in text, text
        assert "score 0." in text and "success" in text and "confidence: " in text
    # a sentence that names no target is refused: the robot does not move, and the follower says why;
    # so is one naming a target the arena does not have, whatever its confidence; 0 turns the first check off
    for said, why in (("sing me a song", "confidence 0.00 is below 0.05"), ("go to T9", "names T9")):
        assert main(["follow", "reacher-goal", "--load", str(out), "--say", said]) == 0
        text = capsys.readouterr().out
        assert why in text and "the robot does not move" in text and "buffer entry" not in text, text
    assert main(["follow", "reacher-goal", "--load", str(out), "--say", "sing me a song", "--min-confidence", "0"]) == 0
    assert "buffer entry" in capsys.readouterr().out
    with pytest.raises(SystemExit) as stop:
        main(["follow", "reacher-goal", "--load", str(out), "--say", "x", "--min-confidence", "2"])
    assert stop.value.code == 2 and "--min-confidence" in capsys.readouterr().err
    # the loaded follower is the saved one: the same choice as in the training run
    follower = goalmap.InstructionFollower.load(out)
    from goalmap.method.say import load_task, say

    again = load_task(out, follower)
    np.testing.assert_array_equal(again.instructions, task.instructions)
    a, b = say(follower, again, sentence), say(follower, again, sentence)
    assert a.entry == b.entry and a.score == b.score and a.meant == k and a.how == "paraphrase"
    assert main(["follow", "reacher-goal", "--load", str(out)]) == 0  # every instruction, as a table
    assert "mean score" in capsys.readouterr().out


def test_a_session_of_sentences_loads_the_model_once(tmp_path, capsys, monkeypatch):
    # `--say -` reads one sentence per line from standard input: the sentence model is loaded once, and
    # every sentence answered (the nonsense refused, the instructions followed)
    import io

    from goalmap.cli import main
    from goalmap.language import sentences

    out = tmp_path / "english"
    assert main(["follow", "masspoint-goal", "--instruction-set", "english", "--budget-steps", "1000", "--demos", "1",
                 "--save", str(out), "--quiet"]) == 0
    capsys.readouterr()
    loads = []
    real = sentences.load_encoder
    monkeypatch.setattr(sentences, "load_encoder", lambda *a, **k: loads.append(a) or real(*a, **k))
    lines = ["go to the rightmost target", "", "purple monkey dishwasher", "make me a sandwich", "Please go to the red target",
             "go to the one nearest the start"]
    monkeypatch.setattr("sys.stdin", io.StringIO("\n".join(lines) + "\n"))
    assert main(["follow", "masspoint-goal", "--load", str(out), "--say", "-"]) == 0
    text = capsys.readouterr().out
    assert text.count("said: ") == 5 and text.count("the robot does not move") == 3, text
    # targets 0 and 4 lie as far from the start: a relation that names no single target is refused, not guessed
    assert "the one nearest the start, and no single target is that" in text
    assert "said: 'purple monkey dishwasher'" in text and text.count("buffer entry") == 2
    assert len(loads) == 1  # one task, one encoder, for the whole session
    # the relation is read against where the demonstrations end, not by the embedding (which reads it as 0)
    assert "read as: reach target 4 (named by its relation to the other targets" in text


def test_cli_say_errors(tmp_path, capsys):
    from goalmap.cli import main

    assert main(["follow", "masspoint-goal", "--demos", "1", "--quiet"]) == 2
    assert "--budget-steps" in capsys.readouterr().err
    assert main(["follow", "masspoint-goal", "--budget-steps", "500", "--demos", "1", "--say", "go"]) == 2
    assert "--instruction-set english" in capsys.readouterr().err
    onehot = tmp_path / "onehot"
    assert main(["follow", "masspoint-goal", "--budget-steps", "500", "--demos", "1", "--quiet",
                 "--save", str(onehot)]) == 0
    capsys.readouterr()
    assert main(["follow", "masspoint-goal", "--load", str(onehot), "--say", "go to T1"]) == 2
    assert "English" in capsys.readouterr().err
    assert main(["follow", "reacher-goal", "--load", str(onehot)]) == 2
    assert "masspoint-goal" in capsys.readouterr().err
    assert main(["follow", "masspoint-goal", "--load", str(onehot), "--budget-steps", "10"]) == 2
    assert main(["follow", "masspoint-goal", "--load", str(tmp_path / "none")]) == 2
    assert main(["follow", "masspoint-goal", "--load", str(onehot)]) == 0  # a one-hot follower, loaded
    capsys.readouterr()
    (onehot / "language.json").write_text("{not json")
    assert main(["follow", "masspoint-goal", "--load", str(onehot), "--say", "go to T1"]) == 2
    assert "language record" in capsys.readouterr().err
    from goalmap.method.say import save_language

    save_language(goalmap.make_task("masspoint-goal", instruction_set="english"), onehot)  # codes of another set
    assert main(["follow", "masspoint-goal", "--load", str(onehot), "--say", "go to T1"]) == 2
    assert "differs" in capsys.readouterr().err
    with pytest.raises(ValueError, match="sentence"):
        from goalmap.method.say import say

        say(goalmap.InstructionFollower.load(onehot),
            goalmap.make_task("masspoint-goal", instruction_set=EnglishInstructions()), "  ")


# -- chapter 10 ----------------------------------------------------------------------------------
def _records():
    def rec(task, method, seed, success):
        splits = {s: {"success": success, "score": 0.05, "accuracy": 0.9, "n": 3, "scores": [0.05] * 3}
                  for s in ("train", "paraphrase", "new-words")}
        curve = [{"steps": b, "score": 0.05 if b > 1000 else 0.5, "success": success, "scores": [0.05],
                  **({"splits": splits} if "english" in method else {})} for b in (1000, 5000)]
        if method.startswith("bc"):
            curve = curve[-1:]
        return {"experiment": "language", "task": task, "method": method, "seed": seed, "curve": curve}

    return [rec(t, m, s, 0.9 - 0.1 * s) for t in ("masspoint-goal", "reacher-goal") for m in METHODS
            for s in (0, 1)]


def test_page_numbers_and_the_paraphrase_check():
    from goalmap.experiments.catalog.language_results import page_numbers, paraphrase_check

    records = _records()
    checks = {c["task"]: c for c in paraphrase_check(records)}
    mg = checks["masspoint-goal"]
    assert mg["reached"] == 5000 and mg["budgets"] == [5000] and mg["success"] == [pytest.approx(0.85)]
    assert mg["holds"] is True and paraphrase_check(records, level=0.9)[0]["holds"] is False
    assert mg["onehot_at_worst"] == pytest.approx(0.85)  # one-hot's own success at that budget
    assert mg["oracle_at_worst"] is None  # no ceilings given
    with_ceiling = paraphrase_check(records, ceilings={"masspoint-goal": {1000: 0.5, 5000: 0.95}})[0]
    assert with_ceiling["oracle_at_worst"] == 0.95  # the ceiling at the least paraphrase success's budget
    assert page_numbers(records, ceilings={"masspoint-goal": {5000: 0.95}})["l1-masspoint-goal-oracle-at-worst"] == "95%"
    numbers = page_numbers(records)
    assert numbers["l1-masspoint-goal-oracle-at-worst"] == "n/a"
    assert numbers["l1-masspoint-goal-ours-english-paraphrase"] == "85%"
    assert numbers["l1-masspoint-goal-ours-english-paraphrase-read"] == "90%"
    assert numbers["l1-masspoint-goal-reached"] == "5,000 steps" and numbers["l1-masspoint-goal-holds"] == "yes"
    assert numbers["l1-masspoint-goal-onehot-at-worst"] == "85%"
    assert numbers["l1-reacher-traj-ours-english-composition"] == "n/a"  # a task the records do not hold
    assert numbers["l1-seeds"] == "2" and numbers["l1-budget"] == "5,000" and numbers["l1-level"] == "80%"
    assert "not among these results" in numbers["l1-composition"]  # no trajectory task: said so, no number
    traj = [{**r, "task": "masspoint-traj", "curve": [{**p, "splits": {**p["splits"], "composition": {
        **p["splits"]["train"], "success": 0.25}}} if "splits" in p else p for p in r["curve"]]} for r in records]
    line = page_numbers(records + traj)["l1-composition"]
    assert line.startswith("on masspoint-traj ours succeeds on 25% of the held-out pairs") and "85%" in line


def test_the_ceiling_check_judges_each_budget_against_the_buffer():
    from goalmap.experiments.catalog.language_results import ceiling_check, ceiling_markdown, page_numbers

    records = _records()  # masspoint-goal: paraphrase success 0.85 at 5,000 steps (and less at 1,000)
    rows = {r["task"]: r for r in ceiling_check(records, {"masspoint-goal": {1000: 0.0, 5000: 0.9}})}
    mg = rows["masspoint-goal"]
    assert mg["budgets"] == [1000, 5000] and mg["ratio"][0] is None  # a ceiling of 0: no share
    assert mg["ratio"][1] == pytest.approx(0.85 / 0.9) and mg["least"] == mg["ratio"][1] and mg["holds"] is True
    assert "reacher-goal" not in rows  # no ceiling given for it
    low = ceiling_check(records, {"masspoint-goal": {5000: 1.0}})[0]
    assert low["holds"] is False and low["least"] == pytest.approx(0.85)
    assert "85% of 100% (85%)" in ceiling_markdown([low]) and "`ours-english`" in ceiling_markdown([low])
    numbers = page_numbers(records, ceilings={"masspoint-goal": {5000: 1.0}})
    assert numbers["l1-masspoint-goal-least-ratio"] == "85%" and numbers["l1-masspoint-goal-least-at"] == "5,000"
    assert numbers["l1-masspoint-goal-ceiling-holds"] == "no" and numbers["l1-ceiling-level"] == "90%"
    assert numbers["l1-reacher-goal-least-ratio"] == "n/a"
    # the grounded reading judged alike, from its own runs (here built as ours-english's)
    assert numbers["l1-masspoint-goal-grounded-least-ratio"] == "85%"
    assert page_numbers([r for r in records if r["method"] != "ours-english-grounded"], ceilings={
        "masspoint-goal": {5000: 1.0}})["l1-masspoint-goal-grounded-least-ratio"] == "n/a"


def test_the_chapter_glues_every_number_it_cites():
    import importlib.util
    import re

    from goalmap.experiments import PROJECT_ROOT
    from goalmap.experiments.catalog.language_results import page_numbers

    spec = importlib.util.spec_from_file_location("book_numbers", PROJECT_ROOT / "tests" / "test_book_numbers.py")
    book_numbers = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(book_numbers)
    HAND_TYPED, _prose = book_numbers.HAND_TYPED, book_numbers._prose

    text = (PROJECT_ROOT / "notebooks" / "10_language.md").read_text()
    assert "notebooks/10_language" in (PROJECT_ROOT / "_toc.yml").read_text()
    prose = _prose(text, "## What it shows")
    assert not HAND_TYPED.findall(prose), HAND_TYPED.findall(prose)
    cited = set(re.findall(r"\{glue:text\}`([^`]+)`", text))
    own = set(re.findall(r"glue\(\"([\w-]+)\"", text))  # glued by the chapter's own cells
    from goalmap.experiments.catalog import understanding as und

    refusal = [{"task": t, "auc": 0.9, "refused": {"paraphrase": 0.0, "new-words": 0.1, "no target": 0.9},
                "by_kind": dict.fromkeys(("request", "question", "nonsense", "other object", "absent target"), 1.0)}
               for t in ("masspoint-goal", "reacher-goal")]
    relational = [{"task": t, "embedding": 0.4, "grounded": 1.0} for t in ("masspoint-goal", "reacher-goal")]
    known = set(page_numbers(_records())) | set(und.page_numbers(refusal, relational)) | own
    assert cited and not cited - known, cited - known
    for caption in re.findall(r"caption: (.*?)\n    name:", text, flags=re.S):
        assert ": " not in caption, caption  # YAML would read a mapping


def test_language_figures():
    from matplotlib.figure import Figure

    from goalmap.experiments.catalog.language_results import split_table
    from goalmap.plots import language as lplots

    a, b = lplots.pca_2d(np.eye(4)[[0, 1, 2, 3, 0]], np.eye(4)[:2])
    assert a.shape == (5, 2) and b.shape == (2, 2)
    with pytest.raises(ValueError, match="shape"):
        lplots.pca_2d(np.eye(4), np.eye(3))
    rows = split_table(_records())
    text = lplots.split_markdown(rows, label=lplots.label)
    assert "ours, English" in text and "| paraphrase |" in text
    assert text.count("**masspoint-goal**") == 1 and text.count("| method |") == 2  # a table per task
    fig = lplots.figure_splits(rows, ["masspoint-goal", "reacher-goal"])
    assert isinstance(fig, Figure) and fig.get_figwidth() <= 6.7 + 1e-9
    task = english_task("masspoint-goal", 0)
    fig = lplots.figure_embeddings(task)
    assert fig.get_figwidth() <= 6.7 + 1e-9 and len(fig.axes) >= 2
