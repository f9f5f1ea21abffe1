"""A grammar per task kind: English sentences for each instruction, in four splits that share no sentence.

``Grammar.of(task).splits(seed=0)`` (or :func:`sentence_splits`) returns
``{"train": [(sentence, instruction_index), ...], "paraphrase": [...],
"new-words": [...], "composition": [...]}``:

- ``"train"``: :data:`goalmap.language.lexicon.TEMPLATES` ``[kind]["train"]``
  filled with :data:`~goalmap.language.lexicon.TRAIN` words;
- ``"paraphrase"``: the same instructions in sentence frames never used in
  training (``"make your way to the blue target"``), with training words;
- ``"new-words"``: training frames, each sentence with at least one
  held-out synonym (``"proceed to the crimson target"``,
  ``"pass the western gate, then reach the leftmost circle"``);
- ``"composition"`` (trajectory tasks only): the (waypoint, target) pairs
  held out of training entirely, in training frames whose noun phrases each
  appear in some training sentence (``"pass the left gate"`` with another
  target, ``"the blue target"`` after another waypoint). Each held-out
  waypoint and target keeps other pairs in training.

Paraphrase and new-words sentences are for the training instructions only.
A target is named by its colour, its place among the targets, or its label
(``T3``); a waypoint by its place among the waypoints or its label
(:mod:`goalmap.language.places`); a place phrase is made only where the
layout makes it unambiguous. Every choice is drawn from the seed, one stream
per (split, instruction), so the sentences are the same on every run.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from goalmap.core.checks import check_int, check_seed
from goalmap.language import places
from goalmap.language.lexicon import NEW_WORDS, TEMPLATES, TRAIN, Lexicon, held_out_words, words

__all__ = ["SPLITS", "Grammar", "SplitSizes", "normalise", "sentence_splits"]

#: The splits, in the order they are drawn (a sentence goes to the first split that draws it).
SPLITS = ("train", "composition", "paraphrase", "new-words")
_SPLIT_IDS = {name: i for i, name in enumerate(SPLITS)}
_TRIES = 60  # draws per wanted sentence before giving up on more distinct ones


@dataclass(frozen=True)
class SplitSizes:
    """Sentences drawn per instruction in each split (at most: fewer when the grammar has no more)."""

    train: int = 16
    paraphrase: int = 6
    new_words: int = 6
    composition: int = 6

    def __post_init__(self):
        for name in ("train", "paraphrase", "new_words", "composition"):
            check_int(getattr(self, name), name, 1 if name == "train" else 0)

    def of(self, split: str) -> int:
        return getattr(self, split.replace("-", "_"))


def _cap(text: str) -> str:
    return text[:1].upper() + text[1:]


def normalise(text: str) -> str:
    """``text`` in lower case, its words (letters and digits) separated by single spaces: how sentences compare."""
    return " ".join(re.findall(r"[a-z0-9]+", text.lower()))


class Grammar:
    """The English descriptions of one layout's instructions (see the module docstring).

    ``kind`` is ``"goal"`` or ``"traj"``; ``targets`` and ``waypoints`` the
    layout (``(k, 2)`` arrays); ``instructions`` the ``(waypoint, target)``
    index of each instruction (waypoint ``-1`` for a goal task), by default
    in :class:`goalmap.Task`'s order.
    """

    def __init__(self, kind: str, targets, waypoints=None, instructions=None, *, margin: float = places.MARGIN):
        if kind not in TEMPLATES:
            raise ValueError(f"kind must be one of {tuple(TEMPLATES)}, got {kind!r}")
        self.kind = kind
        self.targets = places.as_points(targets, "targets")
        self.waypoints = places.as_points(np.zeros((0, 2)) if waypoints is None else waypoints, "waypoints")
        if len(self.targets) == 0:
            raise ValueError("targets must hold at least one target")
        nt, nw = len(self.targets), len(self.waypoints)
        if kind == "traj" and nw == 0:
            raise ValueError("waypoints must hold at least one waypoint for a trajectory task")
        if instructions is None:
            instructions = [(-1, i) for i in range(nt)] if kind == "goal" else \
                [(j, i) for j in range(nw) for i in range(nt)]
        self.instructions = [(int(j), int(i)) for j, i in instructions]
        for j, i in self.instructions:
            if not 0 <= i < nt or not (-1 <= j < nw) or (kind == "traj") != (j >= 0):
                raise ValueError(f"instructions must be (waypoint, target) indices of this layout, got {(j, i)}")
        self.colors = places.color_names(nt)
        """The colour name of each target (``None`` where two targets share it)."""
        self.target_places = places.relations(self.targets, margin)
        self.waypoint_places = places.relations(self.waypoints, margin) if nw else []

    @classmethod
    def of(cls, task, *, margin: float = places.MARGIN) -> "Grammar":
        """The grammar of a :class:`goalmap.Task` (its kind, layout and instruction order)."""
        if not hasattr(task, "instruction_targets") or not hasattr(task, "kind"):
            raise TypeError(f"task must be a goalmap Task, got {type(task).__name__}")
        pairs = list(zip(np.asarray(task.instruction_waypoints).tolist(),
                         np.asarray(task.instruction_targets).tolist()))
        return cls(task.kind, task.targets, task.waypoints if task.kind == "traj" else None, pairs, margin=margin)

    # -- noun phrases ---------------------------------------------------------------------
    def noun_phrases(self, role: str, index: int, lexicon: Lexicon = TRAIN) -> dict[str, list[str]]:
        """The noun phrases naming target or waypoint ``index`` (``role``), by way of naming.

        Keys: ``"color"`` (targets whose colour is their own), ``"place"``
        (where the layout gives one) and ``"label"``; with the
        :data:`~goalmap.language.lexicon.NEW_WORDS` lexicon, only the phrases
        that hold a held-out word (its words with the training nouns as well as
        its own; its label phrases take a held-out noun).
        """
        if role not in ("target", "waypoint"):
            raise ValueError(f"role must be 'target' or 'waypoint', got {role!r}")
        points = self.targets if role == "target" else self.waypoints
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not 0 <= index < len(points):
            raise ValueError(f"index must be an int in [0, {len(points)}), got {index!r}")
        lexicons = (lexicon,) if lexicon is TRAIN else (TRAIN, lexicon)  # held-out words go with training nouns too
        nouns = [n for lx in lexicons for n in (lx.target_nouns if role == "target" else lx.waypoint_nouns)]
        described = nouns + [lx.pronoun for lx in lexicons if lx.pronoun and role == "target"]
        label = f"{'T' if role == 'target' else 'W'}{index}"
        out = {"color": [], "place": [], "label": []}
        color = self.colors[index] if role == "target" else None
        if color is not None:
            out["color"] = [p.format(c=c, n=n) for c in lexicon.colors.get(color, ()) for p in lexicon.color_phrases
                            for n in described]
        rels = (self.target_places if role == "target" else self.waypoint_places)[index]
        pair = len(points) == 2
        for rel in rels:
            key = rel.replace("extreme:", "side:") if pair and rel.replace("extreme:", "side:") in lexicon.places \
                else rel
            out["place"] += [p.format(n=n) for p in lexicon.places.get(key, ()) for n in described]
        out["label"] = [p.format(n=n, L=label) for p in lexicon.label_phrases for n in nouns if "{n}" in p] + \
            [p.format(L=label) for p in lexicon.label_phrases if "{n}" not in p]
        if lexicon is not TRAIN:
            new = held_out_words()
            out = {k: [p for p in v if words(p) & new] for k, v in out.items()}
        return {k: list(dict.fromkeys(v)) for k, v in out.items() if v}

    # -- reading a sentence ------------------------------------------------------------------
    def parse(self, sentence: str) -> int | None:
        """The instruction ``sentence`` names, read by its noun phrases; ``None`` when it names none or several.

        A sentence names a target (and, on a trajectory task, a waypoint) by
        any noun phrase of this grammar, training or held-out words
        (:meth:`noun_phrases`); case, hyphens and punctuation aside. Longer
        phrases are matched first, each word once. The frame is not read:
        ``"head for the blue target"`` names target 0 whatever its verb.
        """
        if not isinstance(sentence, str):
            raise TypeError(f"sentence must be a string, got {type(sentence).__name__}")
        text = f" {normalise(sentence)} "
        found = {}
        for role, count in (("target", len(self.targets)), ("waypoint", len(self.waypoints))):
            phrases = sorted({(normalise(p), i) for i in range(count) for lex in (TRAIN, NEW_WORDS)
                              for ps in self.noun_phrases(role, i, lex).values() for p in ps},
                             key=lambda pi: (-len(pi[0]), pi))
            named = set()
            for phrase, i in phrases:
                if f" {phrase} " in text:
                    named.add(i)
                    text = text.replace(f" {phrase} ", " | ")
            found[role] = named
        if len(found["target"]) != 1 or (self.kind == "traj") != (len(found["waypoint"]) == 1) \
                or (self.kind == "goal" and found["waypoint"]) or len(found["waypoint"]) > 1:
            return None
        pair = (next(iter(found["waypoint"])) if self.kind == "traj" else -1, next(iter(found["target"])))
        return self.instructions.index(pair) if pair in self.instructions else None

    # -- sentences -------------------------------------------------------------------------
    def _options(self, split: str, role: str, index: int, used: dict) -> list[tuple[str, str, bool]]:
        """The ``(naming, phrase, novel)`` choices for the noun phrase of one point in ``split``."""
        options = [(k, p, False) for k, ps in self.noun_phrases(role, index, TRAIN).items() for p in ps]
        if split == "composition":  # only the phrases training used for this very point
            options = [o for o in options if o[1] in used.get((role, index), ())]
        if split == "new-words":
            options += [(k, p, True) for k, ps in self.noun_phrases(role, index, NEW_WORDS).items() for p in ps]
        return options

    def _draw(self, split: str, k: int, n: int, seed: int, seen: set, used: dict) -> list[str]:
        """``n`` distinct sentences of ``split`` for instruction ``k``, none of them in ``seen``.

        The frames and the ways of naming the target take turns (from a
        seeded start); the rest is drawn. A draw already made is drawn again,
        at random, up to a bound: then fewer sentences are returned.
        """
        j, i = self.instructions[k]
        rng = np.random.default_rng([seed, _SPLIT_IDS[split], k])
        frames = TEMPLATES[self.kind]["paraphrase" if split == "paraphrase" else "train"]
        novel_ok = split == "new-words"
        verbs = [(v, False) for v in TRAIN.verbs] + [(v, True) for v in NEW_WORDS.verbs if novel_ok]
        wverbs = [(v, False) for v in TRAIN.waypoint_verbs] + [(v, True) for v in NEW_WORDS.waypoint_verbs if novel_ok]
        t_opts = self._options(split, "target", i, used)
        w_opts = self._options(split, "waypoint", j, used) if j >= 0 else [("", "", False)]
        if not t_opts or not w_opts:
            return []
        namings = sorted({o[0] for o in t_opts})
        f0, n0 = int(rng.integers(len(frames))), int(rng.integers(len(namings)))
        out: list[str] = []
        misses = 0
        while len(out) < n and misses < _TRIES * n:
            turn = len(out) if misses == 0 else int(rng.integers(1 << 30))
            frame, naming = frames[(f0 + turn) % len(frames)], namings[(n0 + turn) % len(namings)]
            pick = [o for o in t_opts if o[0] == naming]
            t, w = pick[int(rng.integers(len(pick)))], w_opts[int(rng.integers(len(w_opts)))]
            v, wv = verbs[int(rng.integers(len(verbs)))], wverbs[int(rng.integers(len(wverbs)))]
            novel = t[2] or w[2] or ("{v}" in frame and v[1]) or ("{wv}" in frame and wv[1])
            sentence = _cap(frame.format(t=t[1], v=v[0], w=w[1], wv=wv[0]))
            if sentence in seen or (novel_ok and not novel):
                misses += 1
                continue
            misses = 0
            seen.add(sentence)
            out.append(sentence)
            if split == "train":
                used.setdefault(("target", i), set()).add(t[1])
                if j >= 0:
                    used.setdefault(("waypoint", j), set()).add(w[1])
        return out

    def held_out_pairs(self, seed: int = 0, count: int | None = None) -> list[tuple[int, int]]:
        """The (waypoint, target) pairs held out for composition, drawn from ``seed``.

        ``count`` pairs (default: as many as the smaller of the waypoints and
        targets), each waypoint and each target in at most one of them, so
        every waypoint and target keeps at least one pair in training; none
        for a goal task, or with a single waypoint or target.
        """
        seed = check_seed(seed)
        if self.kind != "traj":
            return []
        nw, nt = len(self.waypoints), len(self.targets)
        most = min(nw, nt) if nw >= 2 and nt >= 2 else 0
        count = most if count is None else check_int(count, "count", 0)
        if count > most:
            raise ValueError(f"count must be at most {most} for {nw} waypoints and {nt} targets (each waypoint "
                             f"and target must keep a pair in training), got {count}")
        rng = np.random.default_rng([seed, 99])
        ways, tgts = rng.permutation(nw)[:count], rng.permutation(nt)[:count]
        pairs = sorted((int(a), int(b)) for a, b in zip(ways, tgts))
        return [p for p in pairs if p in self.instructions]

    def splits(self, *, seed: int = 0, sizes: SplitSizes | None = None,
               held_out: int | None = None) -> dict[str, list[tuple[str, int]]]:
        """The four splits (three for a goal task): ``split -> [(sentence, instruction_index), ...]``.

        ``sizes`` gives the sentences per instruction (:class:`SplitSizes`);
        ``held_out`` the number of (waypoint, target) pairs held out for
        composition (:meth:`held_out_pairs`). No sentence is in two splits.
        """
        seed = check_seed(seed)
        sizes = SplitSizes() if sizes is None else sizes
        if not isinstance(sizes, SplitSizes):
            raise TypeError(f"sizes must be a SplitSizes, got {type(sizes).__name__}")
        held = set(self.held_out_pairs(seed, held_out))
        known = [k for k, p in enumerate(self.instructions) if p not in held]
        out = {name: [] for name in SPLITS if name != "composition" or self.kind == "traj"}
        seen: set = set()
        used: dict = {}
        for k in known:
            out["train"] += [(s, k) for s in self._draw("train", k, sizes.train, seed, seen, used)]
        for split in out:
            if split == "train":
                continue
            members = [k for k, p in enumerate(self.instructions) if p in held] if split == "composition" else known
            for k in members:
                out[split] += [(s, k) for s in self._draw(split, k, sizes.of(split), seed, seen, used)]
        return out


def sentence_splits(task, *, seed: int = 0, sizes: SplitSizes | None = None,
                    held_out: int | None = None) -> dict[str, list[tuple[str, int]]]:
    """``Grammar.of(task).splits(...)``: the English sentences of every instruction of ``task``, by split."""
    return Grammar.of(task).splits(seed=seed, sizes=sizes, held_out=held_out)
