"""A task's English sentences followed split by split (the sentences it was trained on, held-out paraphrases,
new words, new compositions): what ``goalmap follow --instruction-set english`` prints and experiment L1 records."""

from __future__ import annotations

import numpy as np

__all__ = ["evaluate_splits", "grounded_reading", "nearest_instruction"]


def nearest_instruction(task, codes: np.ndarray) -> np.ndarray:
    """The instruction whose code lies nearest each of ``codes`` (Euclidean)."""
    ref = np.asarray(task.instructions, dtype=np.float64)
    d = ((np.asarray(codes, dtype=np.float64)[:, None] - ref[None]) ** 2).sum(axis=-1)
    return np.argmin(d, axis=1)


def evaluate_splits(task, follow, *, splits=None, read=None) -> dict:
    """Each split of ``task``'s sentences followed: ``split -> {"score", "success", "accuracy", "n", "scores"}``.

    ``follow(codes, instruction_indices)`` returns the scores of following
    each code meant as each instruction (``InstructionFollower.follow_codes``
    or ``BCFollower.follow_codes``, first item). ``read(sentences, codes)``,
    if given, returns the codes followed instead of the sentences' own (a
    reading step before the follower, such as :func:`grounded_reading`).
    """
    out = {}
    for split in (splits or task.language.splits):
        codes, idx = task.language.split_codes(split)
        if len(idx) == 0:
            continue
        if read is not None:
            codes = np.asarray(read([s for s, _ in task.language.split(split)], codes), dtype=codes.dtype)
        scores = np.asarray(follow(codes, idx), dtype=np.float64)
        out[split] = {"score": float(scores.mean()), "success": float(task.success(scores).mean()),
                      "accuracy": float(np.mean(nearest_instruction(task, codes) == idx)), "n": int(len(idx)),
                      "scores": scores.tolist()}
    return out


def grounded_reading(task, places: dict):
    """``read(sentences, codes)`` for :func:`evaluate_splits`: a sentence that names a target by its relation to
    the others (:func:`goalmap.language.relations.ground`) is followed as that instruction's code, every other
    by its own code; what ``goalmap follow --say`` does (ours). ``places``: where the demonstrations start and
    end, as the fitted follower records them (:func:`goalmap.method.inputs.demo_places`). On trajectory tasks
    no sentence is grounded."""
    from goalmap.language.relations import ground

    ends, start = places["demo_ends"], places["demo_start"]
    ref = np.asarray(task.instructions)

    def read(sentences, codes):
        out = np.array(codes, copy=True)
        if task.kind != "goal" or any(e is None for e in ends):
            return out
        for j, sentence in enumerate(sentences):
            k = ground(sentence, np.asarray(ends, dtype=np.float64), start)
            if k is not None:
                out[j] = ref[k]
        return out

    return read
