"""Typed sentences: an English follower trained, saved, loaded and asked to follow what one types.

What ``goalmap follow`` does with ``--instruction-set english`` and ``--say``:

- :func:`fit_english`: the follower fitted on the demonstrations labelled
  with every training sentence of their instruction (as Experiment L1's
  ``ours-english``, :mod:`goalmap.experiments.catalog.language`);
- :func:`save_language` / :func:`load_task`: beside a saved follower,
  ``language.json`` records the English instruction set (encoder,
  projection, sizes, seed); the task is rebuilt from it (the same sentences,
  projection and codes: checked against the follower's record of its task);
- :func:`say`: one typed sentence encoded, given a confidence that it was
  understood (:mod:`goalmap.language.understanding`, ours) and refused below
  ``min_confidence`` or when it names what the arena does not have; else
  mapped to a goal and a buffer entry, rolled out, and scored against the
  instruction it was meant as when that is known
  (:meth:`goalmap.language.TaskLanguage.meaning`).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from goalmap.core.io import write_bytes_atomic
from goalmap.envs import split_task_name

__all__ = ["LANGUAGE_FILE", "Said", "describe", "fit_english", "load_task", "save_language", "say"]

LANGUAGE_FILE = "language.json"
FORMAT = "goalmap.language/1"


def fit_english(task, buffer, demos, *, seed: int = 0, sentences_per_demo: int | None = None, config=None,
                progress: bool = False):
    """A follower of ``task`` (English) fitted on ``demos`` labelled with sentences: each demonstration once
    per training sentence of its instruction (``sentences_per_demo``; default: all of them)."""
    from goalmap.method.follower import InstructionFollower

    language = _english(task)
    if sentences_per_demo is None:
        counts = np.bincount([k for _, k in language.split("train")], minlength=task.n_instructions)
        sentences_per_demo = int(counts.max())
    labelled = language.label_demos(demos, per_demo=sentences_per_demo, seed=seed)
    return InstructionFollower(config, progress=progress).fit(task, buffer, labelled, seed=seed)


def _english(task):
    from goalmap.language import TaskLanguage

    if not isinstance(getattr(task, "language", None), TaskLanguage):
        raise ValueError(f"task {getattr(task, 'name', task)!r} has no English instruction set (make it with "
                         f"instruction_set='english')")
    return task.language


def save_language(task, path) -> Path:
    """Write ``path/language.json``: what rebuilds ``task``'s English instruction set. Returns its path."""
    spec = task._instruction_set_arg()  # the spec with its seed: the same sentences and codes
    if not isinstance(spec.encoder, str):
        raise ValueError("only a named encoder (goalmap.language.ENCODERS) can be saved, not an encoder object")
    record = {"format": FORMAT, "task": task.name, "spec": dataclasses.asdict(spec)}
    out = Path(path) / LANGUAGE_FILE
    write_bytes_atomic(out, json.dumps(record, indent=1, sort_keys=True).encode())
    return out


def load_task(path, follower):
    """The English task a follower saved in ``path`` follows (from ``language.json`` and its record of the task)."""
    from goalmap.language import EnglishInstructions, SplitSizes
    from goalmap.tasks import make_task

    file = Path(path) / LANGUAGE_FILE
    if not file.is_file():
        raise ValueError(f"{path} holds a follower without English instructions (no {LANGUAGE_FILE}): train one with "
                         f"--instruction-set english --save DIR")
    try:
        record = json.loads(file.read_text())
        spec = dict(record["spec"])
        spec["sizes"] = SplitSizes(**spec["sizes"])
        spec = EnglishInstructions(**spec)
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ValueError(f"{file} is not a goalmap language record: {exc}") from exc
    if record.get("format") != FORMAT:
        raise ValueError(f"{file} has an unknown format {record.get('format')!r}")
    info = follower.info.get("task") or {}
    name = record["task"]
    kwargs = {}
    if "targets" in info:
        kwargs["targets"] = info["targets"]
    if "waypoints" in info and split_task_name(name)[1] == "traj":
        kwargs["waypoints"] = info["waypoints"]
    task = make_task(name, instruction_set=spec, action_space=info.get("action_space", "default"), **kwargs)
    if info:
        recorded = dict(info)
        mine = np.asarray(task.instructions, dtype=np.float64)
        theirs = np.asarray(recorded.get("instructions", mine), dtype=np.float64)
        if theirs.shape == mine.shape and np.allclose(theirs, mine, rtol=0, atol=1e-5):
            recorded["instructions"] = mine.tolist()  # the codes refitted here: equal up to rounding
        task.check_same(recorded, "this follower")
    return task


@dataclass
class Said:
    """What :func:`say` found for one sentence."""

    sentence: str
    confidence: float
    """How typical the sentence is of the trained instructions: the share of held-out sentences it is at
    least as typical as (:meth:`goalmap.language.understanding.Understanding.confidence`)."""
    refused: str | None
    """Why the follower did not move (``None``: it did); the fields below are then ``None``."""
    goal: np.ndarray | None
    """The goal searched for (CEM's ``g*``, or the chosen entry's goal by enumeration)."""
    entry: int | None
    """The buffer entry whose controller was run."""
    entry_goal: np.ndarray | None
    """That entry's goal."""
    reached: np.ndarray | None
    """The goal the rollout reached (the task's goal of the followed trajectory)."""
    read_as: int
    """The instruction whose code lies nearest the sentence's (what the follower understood)."""
    meant: int | None
    """The instruction the sentence was meant as, when known."""
    how: str | None
    """How that is known: the split holding the sentence, or ``"grammar"``."""
    score: float | None
    """The task's metric for ``meant`` (``None`` when unknown or refused)."""
    success: bool | None
    trajectory: object = None
    grounded: bool = False
    """Whether a relation to the other targets named the instruction (ours), rather than the embedding."""


def say(follower, task, sentence: str, *, search: str | None = None, seed: int = 0,
        min_confidence: float | None = None) -> Said:
    """Follow one typed ``sentence`` with ``follower`` on ``task`` (English): see :class:`Said`.

    ``min_confidence``: refuse (do not move) below this confidence; ``None``:
    :data:`goalmap.language.understanding.MIN_CONFIDENCE`; ``0``: never refuse on confidence (a sentence naming
    a label the arena does not have is still refused)."""
    from goalmap.language.understanding import MIN_CONFIDENCE

    language = _english(task)
    if not isinstance(sentence, str) or not sentence.strip():
        raise ValueError(f"sentence must be a non-empty string, got {sentence!r}")
    least = MIN_CONFIDENCE if min_confidence is None else float(min_confidence)
    if not 0.0 <= least <= 1.0:
        raise ValueError(f"min_confidence must lie in [0, 1], got {min_confidence!r}")
    conf, absent = language.understood([sentence])
    confidence = float(conf[0])
    code = task.encode_sentences([sentence])
    ref = np.asarray(task.instructions, dtype=np.float64)
    read_as = int(np.argmin(((ref - code.astype(np.float64)) ** 2).sum(axis=1)))
    meant, how = language.meaning(sentence)
    grounded, unclear = _grounded(follower, task, sentence)
    refused = None
    if absent[0]:
        refused = f"it names {', '.join(absent[0])}, which this arena does not have"
    elif unclear is not None:  # a relation that names no single target: not left to the embedding's guess
        refused = unclear
    elif grounded is not None:  # a relation to the others, read against where the demonstrations end (ours)
        code, read_as = np.asarray(task.instructions[grounded:grounded + 1], dtype=np.float32), grounded
    elif confidence < least:
        refused = (f"confidence {confidence:.2f} is below {least:.2f}: the sentence is less typical of the "
                   f"trained instructions than {1 - least:.0%} of held-out sentences")
    if refused is not None:
        return Said(sentence, confidence, refused, None, None, None, None, read_as, meant, how, None, None)
    sel = follower.select(code, search=search, seed=seed)
    trajectory = task.rollout(sel.params)
    score = success = None
    if meant is not None:
        score = float(task.score(trajectory, np.array([meant]))[0])
        success = bool(task.success(score))
    return Said(sentence, confidence, None, sel.goals[0], int(sel.index[0]), np.asarray(sel.entry_goals[0]).copy(),
                task.goals(trajectory)[0], read_as, meant, how, score, success, trajectory, grounded is not None)


def _grounded(follower, task, sentence: str) -> tuple[int | None, str | None]:
    """``(instruction, None)`` for the instruction ``sentence`` names by a relation to the others (goal tasks),
    read against the follower's record of where its demonstrations end; ``(None, why)`` for a relation that
    names no single one; ``(None, None)`` otherwise (:mod:`goalmap.language.relations`)."""
    from goalmap.language.relations import ambiguous, ground

    ends, start = follower.info.get("demo_ends"), follower.info.get("demo_start")
    if task.kind != "goal" or not ends or any(e is None for e in ends):
        return None, None
    ends = np.asarray(ends, dtype=np.float64)
    return ground(sentence, ends, start), ambiguous(sentence, ends, start)


def describe(task, said: Said) -> list[str]:
    """The lines ``goalmap follow --say`` prints for ``said``."""
    def pts(g):
        return ", ".join(f"{v:+.3f}" for v in np.asarray(g, dtype=np.float64))

    lines = [f"said: {said.sentence!r}",
             f"  confidence: {said.confidence:.2f} (the share of held-out sentences it is at least as typical as)"]
    if said.refused is not None:
        return lines + [f"  not followed: {said.refused}; the robot does not move"]
    how_read = ("named by its relation to the other targets (where the demonstrations end)" if said.grounded
                else "the nearest instruction code")
    lines += [f"  read as: {task.meanings[said.read_as]} ({how_read})",
              f"  goal: ({pts(said.goal)}); buffer entry {said.entry} (its goal ({pts(said.entry_goal)})); "
              f"reached ({pts(said.reached)})"]
    if said.meant is None:
        lines.append("  meant as: unknown (not a sentence of the task's splits, and its grammar names no single "
                     "instruction in it): no score")
    else:
        where = "its grammar" if said.how == "grammar" else f"the {said.how} split"
        lines.append(f"  meant as: {task.meanings[said.meant]} (from {where}); score {said.score:.4f}, success "
                     f"{'yes' if said.success else 'no'} (threshold {task.success_threshold})")
    return lines
