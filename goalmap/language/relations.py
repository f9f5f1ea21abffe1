"""Targets named by their relation to the others ("the rightmost", "the second from the left"; ours).

A sentence embedding places "the leftmost target" and "the rightmost
target" close together: the two differ by one word of opposite meaning, and
an encoder trained for similarity of topic reads them as nearly the same
sentence. Chapter 10 measures how often such sentences are read as the
instruction they name (:func:`relational_split`, a held-out split of its
own), and this module adds what reads them: a **grounding step** that
parses the relation and applies it to where the instructions' demonstrations
end (:func:`ground`), no embedding involved.

Relations, for the targets of a goal task (points ``(k, 2)``, ``x`` to the
right, ``y`` up):

- an extreme along a side: ``leftmost``, ``rightmost``, ``topmost`` /
  ``highest`` / ``uppermost``, ``bottommost`` / ``lowest``, or ``furthest
  to the left`` (right, top, bottom);
- an ordinal from a side: ``the second target from the left`` (first to
  fifth, or 1st to 5th);
- the distance to the start: ``nearest the start`` / ``closest to the start``
  / ``furthest from the start``.

A relation names a target only when it is unambiguous: the target it picks
is more than :data:`MARGIN` ahead of the next along that ordering. The
grounding reads where the demonstrations of each instruction end, never the
arena's own coordinates; the split's sentences are written from the arena's
coordinates (the person who gives an instruction sees the arena).
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["MARGIN", "ORDINALS", "SIDES", "ambiguous", "describe_relation", "ground", "parse", "referent",
           "relational_split"]

#: How far ahead (arena units) a target must be of the next along an ordering for a relation to name it.
MARGIN = 0.05
#: The sides a relation can read from: ``side -> (axis, sign)``: the target furthest that way has the
#: largest ``sign * point[axis]``.
SIDES = {"left": (0, -1.0), "right": (0, 1.0), "top": (1, 1.0), "bottom": (1, -1.0)}
#: Ordinal words, by rank (1-based).
ORDINALS = {"first": 1, "second": 2, "third": 3, "fourth": 4, "fifth": 5,
            "1st": 1, "2nd": 2, "3rd": 3, "4th": 4, "5th": 5}

_EXTREME = {"leftmost": "left", "rightmost": "right", "topmost": "top", "highest": "top", "uppermost": "top",
            "bottommost": "bottom", "lowest": "bottom", "lowermost": "bottom"}
_ORD = "|".join(ORDINALS)
_SIDE = "left|right|top|bottom"
_PATTERNS = (
    (re.compile(rf"\b({_ORD})\b(?:\s+\w+){{0,3}}?\s+from\s+the\s+({_SIDE})\b"), "ordinal"),
    (re.compile(rf"\b(?:furthest|farthest)\s+(?:to\s+the\s+)?({_SIDE})\b"), "extreme-phrase"),
    (re.compile(r"\b(" + "|".join(_EXTREME) + r")\b"), "extreme"),
    (re.compile(r"\b(nearest|closest)\s+(?:to\s+)?(?:the\s+|where\s+you\s+)?start"), "near"),
    (re.compile(r"\b(furthest|farthest)\s+from\s+(?:the\s+|where\s+you\s+)?start"), "far"),
)


def parse(sentence: str) -> tuple | None:
    """The relation ``sentence`` states, or ``None``: ``("side", side, rank)`` (rank 1 is the extreme) or
    ``("start", rank)`` (rank 1 nearest the start, -1 furthest). Only one relation per sentence: two
    different ones give ``None``."""
    if not isinstance(sentence, str):
        raise TypeError(f"sentence must be a string, got {type(sentence).__name__}")
    text = " ".join(re.sub(r"[^\w\s-]", " ", sentence.lower()).replace("-", " ").split())
    found = set()
    for pattern, kind in _PATTERNS:
        for m in pattern.finditer(text):
            if kind == "ordinal":
                found.add(("side", m.group(2), ORDINALS[m.group(1)]))
            elif kind == "extreme-phrase":
                found.add(("side", m.group(1), 1))
            elif kind == "extreme":
                found.add(("side", _EXTREME[m.group(1)], 1))
            elif kind == "near":
                found.add(("start", 1))
            else:
                found.add(("start", -1))
        if kind == "ordinal" and found:
            break  # "the second from the left" is not also "left"
    return next(iter(found)) if len(found) == 1 else None


def referent(relation: tuple, points, start=None) -> int | None:
    """The index among ``points`` ``(k, 2)`` that ``relation`` (:func:`parse`'s) names, or ``None`` when no
    point stands :data:`MARGIN` apart from the next in that ordering (or the rank is beyond ``k``).
    ``start`` ``(2,)`` is needed by the relations to the start."""
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ValueError(f"points must have shape (k, 2) with k >= 2, got {p.shape}")
    if relation[0] == "side":
        _, side, rank = relation
        axis, sign = SIDES[side]
        key = -sign * p[:, axis]  # ascending: the furthest that way first
    else:
        if start is None:
            raise ValueError("a relation to the start needs start")
        rank = relation[1]
        key = np.linalg.norm(p - np.asarray(start, dtype=np.float64), axis=1)
        if rank < 0:
            key, rank = -key, -rank
    if not 1 <= rank <= len(p):
        return None
    order = np.argsort(key, kind="stable")
    gaps = np.diff(key[order])
    before = gaps[rank - 2] if rank >= 2 else np.inf
    after = gaps[rank - 1] if rank <= len(gaps) else np.inf
    return int(order[rank - 1]) if min(before, after) > MARGIN else None


def ground(sentence: str, points, start=None) -> int | None:
    """The index among ``points`` (where each instruction's demonstrations end) that ``sentence`` names by a
    relation, or ``None`` (no relation, or an ambiguous one)."""
    relation = parse(sentence)
    if relation is None or (relation[0] == "start" and start is None):
        return None
    return referent(relation, points, start)


def describe_relation(relation: tuple) -> str:
    """A relation (:func:`parse`'s) in words: ``"second from the left"``, ``"nearest the start"``."""
    if relation[0] == "side":
        _, side, rank = relation
        words = ("first", "second", "third", "fourth", "fifth")
        return f"furthest to the {side}" if rank == 1 else f"{words[rank - 1] if rank <= 5 else rank} from the {side}"
    return "nearest the start" if relation[1] > 0 else "furthest from the start"


def ambiguous(sentence: str, points, start=None) -> str | None:
    """Why ``sentence`` names no single target although it states a relation (``"no single target is nearest
    the start by more than 0.05"``), or ``None`` when it states none or names one: a sentence that does
    should not be followed by its embedding's guess instead."""
    relation = parse(sentence)
    if relation is None or (relation[0] == "start" and start is None):
        return None
    if referent(relation, points, start) is not None:
        return None
    return (f"it names a target as the one {describe_relation(relation)}, and no single target is that by more "
            f"than {MARGIN:g} (where the demonstrations end)")


_FRAMES = ("Go to the {r} target", "Please reach the {r} one", "Head for the {r} target, please",
           "Could you move to the {r} target?", "I want you at the {r} one")
_ORDINAL_FRAMES = ("Go to the {o} target from the {s}", "Please reach the {o} one from the {s}",
                   "Head for the {o} target from the {s}, please")
_PHRASES = {"left": ("leftmost", "the target furthest to the left"), "right": ("rightmost", "the target furthest "
                                                                                            "to the right"),
            "top": ("highest", "the target furthest to the top"), "bottom": ("lowest", "the target furthest to "
                                                                                   "the bottom")}


def relational_split(points, start) -> list[tuple[str, int]]:
    """``[(sentence, target index), ...]``: sentences naming each target of ``points`` ``(k, 2)`` (the arena's
    targets) by a relation that is unambiguous there, in several frames; ``start`` ``(2,)`` the arena's start.

    Extremes (in five frames) and ordinals (in three) from each side, and nearest / furthest from the start (or, for ``furthest to the ...``, as a phrase of its own). Deterministic, no draw.
    """
    p = np.asarray(points, dtype=np.float64)
    out = []
    ordinal_words = ("first", "second", "third", "fourth", "fifth")
    for side in SIDES:
        for rank in range(1, len(p) + 1):
            k = referent(("side", side, rank), p)
            if k is None:
                continue
            if rank == 1:
                word, phrase = _PHRASES[side]
                out += [(f.format(r=word), k) for f in _FRAMES]
                out.append((f"Go to {phrase}", k))
            if rank >= 2:
                out += [(f.format(o=ordinal_words[rank - 1], s=side), k) for f in _ORDINAL_FRAMES]
    for rank, words in ((1, ("target nearest the start", "one closest to the start")),
                        (-1, ("target furthest from the start", "one farthest from the start"))):
        k = referent(("start", rank), p, start)
        if k is not None:
            out += [(f"Go to the {w}", k) for w in words]
    seen, unique = set(), []
    for s, k in out:
        if s not in seen:
            seen.add(s)
            unique.append((s, k))
    return unique
