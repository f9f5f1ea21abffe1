"""The two kinds of task (paper section 4.1.1), each one record of what it decides, and their instruction codes.

A task's name is ``<environment>-<kind>``. Everything that differs between
the kinds is one :class:`KindSpec` in :data:`KIND_SPECS`: the goal's size,
and the method's defaults on it (the follower's trajectory encoder, goal
search and goal space, and the exploration's focus). The follower
(:meth:`goalmap.method.follower_config.FollowerConfig.for_task`) and the
exploration (:meth:`goalmap.method.exploration.GEPConfig.for_task`) read
them here; nothing else decides by a task's kind. How an instruction is
coded (one-hot, random binary, English sentences, or given codes) is here too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Size of the random binary codes of the unfamiliar instruction set (ours).
RANDOM_BINARY_DIM = 8


@dataclass(frozen=True)
class KindSpec:
    """What a kind of task decides: its goals, and the method's defaults on it."""

    goal_dim: int
    """Size of a goal: ``o_T`` (2) or ``(o_mid, o_T)`` (4)."""
    encoder: str
    """Name of the follower's default trajectory encoder (:mod:`goalmap.method.encoders`)."""
    words: str
    """What its instructions ask, in words."""
    search: str = "cem"
    """The follower's default goal search (``"cem"``: Algorithm 2; ``"enumerate"``: over the buffer)."""
    goal_space: str = "task"
    """The follower's default goal space (:mod:`goalmap.method.goal_spaces`)."""
    exploration: tuple = ()
    """The method's exploration on it: ``(field, value)`` pairs of :class:`~goalmap.method.exploration.GEPConfig`
    that differ from the paper's uniform GEP."""


#: The two kinds of task (paper section 4.1.1). Goal tasks: CEM on ``g = o_T`` and the paper's uniform GEP.
#: Trajectory tasks (ours): enumeration on the latent ``h``; half of each round's GEP candidates perturb the
#: stored controller whose trajectory is most like a demonstration's (8 points equally spaced in time), the
#: pick of experiment T1 by its rule written before its runs (``ours-latent-shapefocus``).
KIND_SPECS = {
    "goal": KindSpec(goal_dim=2, encoder="final-observation", words="reach a target", search="cem",
                     goal_space="task"),
    "traj": KindSpec(goal_dim=4, encoder="gru-autoencoder", words="pass a waypoint, then reach a target",
                     search="enumerate", goal_space="latent",
                     exploration=(("focus_fraction", 0.5), ("focus_points", 8))),
}


def kind_spec(kind: str) -> KindSpec:
    """The record of the kind of task ``kind`` (``"goal"`` or ``"traj"``)."""
    if kind not in KIND_SPECS:
        raise ValueError(f"kind must be one of {tuple(KIND_SPECS)}, got {kind!r}")
    return KIND_SPECS[kind]


def onehot_codes(kind: str, n_targets: int, n_waypoints: int) -> np.ndarray:
    if kind == "goal":
        return np.eye(n_targets, dtype=np.float32)
    eye_w, eye_t = np.eye(n_waypoints), np.eye(n_targets)
    return np.array([np.concatenate([eye_w[j], eye_t[i]]) for j in range(n_waypoints)
                     for i in range(n_targets)], dtype=np.float32)


def random_binary_codes(n: int, dim: int = RANDOM_BINARY_DIM, seed: int | None = 0) -> np.ndarray:
    """``n`` distinct, non-zero random binary codes of size ``dim``, in random order."""
    if n > 2**dim - 1:
        raise ValueError(f"cannot draw {n} distinct non-zero binary codes of size {dim}")
    rng = np.random.default_rng(0 if seed is None else seed)
    ints = rng.choice(np.arange(1, 2**dim), size=n, replace=False)
    return ((ints[:, None] >> np.arange(dim)[None]) & 1).astype(np.float32)


#: The instruction sets a task names (:func:`instruction_codes`); an array of codes is also one.
INSTRUCTION_SETS = ("onehot", "random-binary", "english")


def instruction_codes(task, instruction_set, seed) -> tuple[np.ndarray, object]:
    """The codes ``(n_instructions, code_dim)`` float32 of ``task``'s instructions under ``instruction_set`` (a
    name of :data:`INSTRUCTION_SETS`, an English instruction set or an array of codes), checked, and the
    task's English sentences (:class:`goalmap.language.TaskLanguage`; ``None`` for any other set)."""
    n, language = len(task.instruction_targets), None
    if isinstance(instruction_set, str):
        if instruction_set == "onehot":
            return onehot_codes(task.kind, len(task.targets), len(task.waypoints)), None
        if instruction_set == "random-binary":
            return random_binary_codes(n, seed=seed), None
        if instruction_set == "english":
            from goalmap.language import EnglishInstructions  # the grammar; its encoder is an optional extra

            instruction_set = EnglishInstructions()
        else:
            raise ValueError(
                f"instruction_set must be one of {INSTRUCTION_SETS}, an EnglishInstructions or an array of codes, "
                f"got {instruction_set!r}"
            )
    if callable(getattr(instruction_set, "build_language", None)):  # an English instruction set
        language = instruction_set.build_language(task, seed)
        instruction_set = language.codes  # checked as any array of codes
    try:
        codes = np.array(instruction_set, dtype=np.float32)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"instruction_set must be a name or an array of codes, got {instruction_set!r}") from exc
    if codes.ndim != 2 or codes.shape[0] != n or codes.shape[1] < 1:
        raise ValueError(f"instruction_set must have shape ({n}, d): one code per instruction, got {codes.shape}")
    if not np.all(np.isfinite(codes)):
        raise ValueError("instruction_set must hold finite codes")
    if len(np.unique(codes, axis=0)) != n:
        raise ValueError("instruction_set must hold distinct codes, one per instruction")
    return codes, language
