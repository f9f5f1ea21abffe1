"""A task's English sentences followed split by split (the sentences it was trained on, held-out paraphrases,
new words, new compositions): what ``goalmap follow --instruction-set english`` prints and experiment L1 records."""

from __future__ import annotations

import numpy as np

__all__ = ["evaluate_splits", "nearest_instruction"]


def nearest_instruction(task, codes: np.ndarray) -> np.ndarray:
    """The instruction whose code lies nearest each of ``codes`` (Euclidean)."""
    ref = np.asarray(task.instructions, dtype=np.float64)
    d = ((np.asarray(codes, dtype=np.float64)[:, None] - ref[None]) ** 2).sum(axis=-1)
    return np.argmin(d, axis=1)


def evaluate_splits(task, follow, *, splits=None) -> dict:
    """Each split of ``task``'s sentences followed: ``split -> {"score", "success", "accuracy", "n", "scores"}``.

    ``follow(codes, instruction_indices)`` returns the scores of following
    each code meant as each instruction (``InstructionFollower.follow_codes``
    or ``BCFollower.follow_codes``, first item).
    """
    out = {}
    for split in (splits or task.language.splits):
        codes, idx = task.language.split_codes(split)
        if len(idx) == 0:
            continue
        scores = np.asarray(follow(codes, idx), dtype=np.float64)
        out[split] = {"score": float(scores.mean()), "success": float(task.success(scores).mean()),
                      "accuracy": float(np.mean(nearest_instruction(task, codes) == idx)), "n": int(len(idx)),
                      "scores": scores.tolist()}
    return out
