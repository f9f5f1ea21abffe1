"""English instruction sets: a task's sentences, their codes, and demonstrations labelled with sentences.

``make_task(name, instruction_set="english", seed=s)`` (or
``instruction_set=EnglishInstructions(encoder="wordllama", ...)``) builds a
:class:`TaskLanguage` for the task (``task.language``) and takes its
instruction codes from it:

- **sentences**: the splits of :mod:`goalmap.language.grammar`, drawn from
  the seed (``task.sentences`` is the training split, ``[(sentence,
  instruction_index), ...]``; ``task.sentence_splits`` every split);
- **a sentence's embedding** is the sentence encoder's
  (:mod:`goalmap.language.encoders`: unit L2 norm, 384-D for MiniLM, 256-D
  for WordLlama), computed once per process and kept;
- **the instruction projection** (ours, on by default) maps each embedding
  onto the directions that tell the training instructions apart
  (:mod:`goalmap.language.projection`: linear discriminant analysis with
  Ledoit-Wolf shrinkage, fitted on the training sentences and their
  instructions only, one block per factor: the target, and the waypoint of a
  trajectory task); a sentence's code is the posterior mean of the factor
  values' codes there (``projection="lda-posterior"``, the default; 4-D on a
  goal task, 5-D on a trajectory task, on the default layouts), or the
  projected embedding itself (``"lda"``); ``projection="none"`` keeps the raw
  embedding (:meth:`TaskLanguage.embed` gives it either way);
- **an instruction's code** (``task.instructions[k]``, what every part of
  goalmap that takes codes reads) is the mean of its training sentences'
  codes (raw embeddings: scaled back to unit norm); an instruction held out
  for composition has no training sentence and takes the mean of its
  composition sentences instead (it is never demonstrated by
  :meth:`TaskLanguage.label_demos`).

To fit the follower on varied phrasings, label the demonstrations with
sentences: :func:`label_demos` gives each demonstration of a training
instruction one of its training sentences (turn about, from a seeded
order) and that sentence's code (``Demos.sentences``, ``Demos.codes``);
:meth:`goalmap.InstructionFollower.fit` trains ``Dist_phi`` on those codes
instead of ``task.instructions[idx]``. Demonstrations of held-out
instructions are dropped, so composition pairs are never demonstrated.
A typed sentence is followed with :func:`encode_sentences` and
:meth:`goalmap.InstructionFollower.follow_codes` (or ``follow_sentences``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from goalmap.core.checks import check_int, check_seed
from goalmap.core.trajectories import Demos
from goalmap.language.encoders import ENCODERS, SentenceEncoder, encode_cached, load_encoder
from goalmap.language.grammar import Grammar, SplitSizes, normalise
from goalmap.language.projection import InstructionProjection

__all__ = ["PROJECTIONS", "EnglishInstructions", "TaskLanguage", "encode_sentences", "label_demos", "split_codes"]

#: The projections of sentence embeddings to codes: ``"lda-posterior"`` (the default: the posterior code),
#: ``"lda"`` (the projected embedding) or ``"none"`` (the raw embedding); :mod:`goalmap.language.projection`.
PROJECTIONS = ("lda-posterior", "lda", "none")


@dataclass(frozen=True)
class EnglishInstructions:
    """An English instruction set: which encoder, which seed, how many sentences, how many pairs held out.

    Pass one as ``make_task(name, instruction_set=EnglishInstructions(...))``;
    ``instruction_set="english"`` is ``EnglishInstructions()``.
    """

    encoder: str | SentenceEncoder = "minilm"
    """``"minilm"`` (default), ``"wordllama"``, or any :class:`~goalmap.language.encoders.SentenceEncoder`."""
    seed: int | None = None
    """Seed of the sentences and of the held-out pairs; ``None``: the task's ``seed`` (0 if it has none)."""
    sizes: SplitSizes = field(default_factory=SplitSizes)
    """Sentences per instruction in each split."""
    held_out: int | None = None
    """(Waypoint, target) pairs held out for composition (trajectory tasks); ``None``: the grammar's default."""
    projection: str = "lda-posterior"
    """``"lda-posterior"``: a code is the posterior mean of the instructions' codes, read off the embedding
    projected onto what tells the training instructions apart (:mod:`goalmap.language.projection`);
    ``"lda"``: the projected embedding itself; ``"none"``: the raw embedding."""
    shrinkage: float | None = None
    """The projection's shrinkage in ``[0, 1]``; ``None``: Ledoit-Wolf's, computed from the training sentences."""

    def __post_init__(self):
        if isinstance(self.encoder, str):
            if self.encoder not in ENCODERS:
                raise ValueError(f"encoder must be one of {tuple(ENCODERS)} or a SentenceEncoder, got {self.encoder!r}")
        elif not isinstance(self.encoder, SentenceEncoder):
            raise TypeError(f"encoder must be a name or a SentenceEncoder, got {type(self.encoder).__name__}")
        if self.seed is not None:
            check_seed(self.seed)
        if not isinstance(self.sizes, SplitSizes):
            raise TypeError(f"sizes must be a SplitSizes, got {type(self.sizes).__name__}")
        if self.held_out is not None:
            check_int(self.held_out, "held_out", 0)
        if self.projection not in PROJECTIONS:
            raise ValueError(f"projection must be one of {PROJECTIONS}, got {self.projection!r}")
        if self.shrinkage is not None:
            if isinstance(self.shrinkage, bool) or not isinstance(self.shrinkage, (int, float)) \
                    or not 0 <= self.shrinkage <= 1:
                raise ValueError(f"shrinkage must be a number in [0, 1] or None, got {self.shrinkage!r}")
            if self.projection == "none":
                raise ValueError("shrinkage is a setting of the LDA projections, not of projection='none'")

    def build_language(self, task, seed=None) -> "TaskLanguage":
        """The :class:`TaskLanguage` of ``task`` (``seed``: the task's, used when :attr:`seed` is ``None``)."""
        return TaskLanguage(task, self, self.seed if self.seed is not None else (0 if seed is None else seed))


class TaskLanguage:
    """A task's English sentences, by split, and their codes (``task.language``; see the module docstring)."""

    def __init__(self, task, spec: EnglishInstructions, seed: int):
        self.spec = spec
        self.seed = check_seed(seed)
        self.grammar = Grammar.of(task)
        self.n_instructions = len(self.grammar.instructions)
        self.splits: dict[str, list[tuple[str, int]]] = self.grammar.splits(seed=self.seed, sizes=spec.sizes,
                                                                            held_out=spec.held_out)
        """``split -> [(sentence, instruction_index), ...]`` (:data:`goalmap.language.grammar.SPLITS`)."""
        composition = self.splits.get("composition", [])
        self.held_out_instructions = np.array(sorted({k for _, k in composition}), dtype=np.int64)
        """The instructions held out of training for composition (never demonstrated by :meth:`label_demos`)."""
        self.train_instructions = np.array(sorted({k for _, k in self.splits["train"]}), dtype=np.int64)
        missing = sorted(set(range(self.n_instructions)) - set(self.train_instructions.tolist())
                         - set(self.held_out_instructions.tolist()))
        if missing:
            raise ValueError(f"instructions {missing} have no sentence: with pairs held out, sizes.composition "
                             f"must be at least 1")
        self.encoder: SentenceEncoder = load_encoder(spec.encoder) if isinstance(spec.encoder, str) else spec.encoder
        self.projection: InstructionProjection | None = None
        """The instruction projection, fitted on the training split only (``None`` with ``projection="none"``)."""
        if spec.projection != "none":
            train = self.splits["train"]  # the training split only: never a held-out sentence
            self.projection = InstructionProjection.fit(
                self.embed([s for s, _ in train]), self.factors(np.array([k for _, k in train])),
                shrinkage=spec.shrinkage, mode="posterior" if spec.projection == "lda-posterior" else "linear")
        self.codes = self._instruction_codes()
        """``(n_instructions, dim)`` float32: each instruction's code (the task's ``instructions``)."""

    @property
    def dim(self) -> int:
        """Size of a code: the projection's, or the encoder's."""
        return int(self.encoder.dim if self.projection is None else self.projection.dim)

    def factors(self, instruction_indices) -> np.ndarray:
        """``(n, f)`` the factors of each instruction: its target (goal task), or its (waypoint, target)."""
        idx = np.asarray(instruction_indices, dtype=np.int64)
        pairs = np.array(self.grammar.instructions, dtype=np.int64).reshape(-1, 2)[idx]
        return pairs[:, 1:] if self.grammar.kind == "goal" else pairs

    def _instruction_codes(self) -> np.ndarray:
        ref = [(s, k) for s, k in self.splits["train"]] + list(self.splits.get("composition", []))
        sentences, idx = [s for s, _ in ref], np.array([k for _, k in ref])
        emb = self.encode(sentences).astype(np.float64)
        out = np.zeros((self.n_instructions, emb.shape[1]))
        for k in range(self.n_instructions):
            mean = emb[idx == k].mean(axis=0)  # training sentences, or composition ones for a held-out pair
            out[k] = mean if self.projection is not None else mean / (np.linalg.norm(mean) or 1.0)
        return out.astype(np.float32)

    def embed(self, sentences, *, cache: bool = True) -> np.ndarray:
        """``(n, encoder.dim)`` float32 raw embeddings of ``sentences`` (each encoded once per process, then kept;
        ``cache=False``: encoded afresh, kept nowhere)."""
        if cache:
            return encode_cached(self.encoder, sentences)
        return np.asarray(self.encoder.encode(sentences), dtype=np.float32)

    def encode(self, sentences, *, cache: bool = True) -> np.ndarray:
        """``(n, dim)`` float32 codes of ``sentences``: their embeddings, projected (:attr:`projection`)."""
        emb = self.embed(sentences, cache=cache)
        return emb if self.projection is None else self.projection.transform(emb)

    @property
    def understanding(self):
        """Whether a sentence is understood (:class:`goalmap.language.understanding.Understanding`): fitted on
        the training sentences' embeddings, calibrated on the calibration half of every held-out split
        (:func:`goalmap.language.understanding.calibration_sentences`); built at first use and kept."""
        if getattr(self, "_understanding", None) is None:
            from goalmap.language.understanding import Understanding, calibration_sentences

            train = self.splits["train"]
            calibration = calibration_sentences(self.splits)
            self._understanding = Understanding.fit(self.embed([s for s, _ in train]),
                                                    np.array([k for _, k in train], dtype=np.int64),
                                                    self.embed([s for s, _ in calibration]))
        return self._understanding

    def understood(self, sentences) -> tuple[np.ndarray, list[list[str]]]:
        """``(confidence (n,), absent names per sentence)`` of ``sentences`` (:mod:`goalmap.language.understanding`)."""
        from goalmap.language.understanding import absent_names

        sentences = list(sentences)
        conf = self.understanding.confidence(self.embed(sentences)) if sentences else np.zeros(0)
        absent = [absent_names(s, len(self.grammar.targets), len(self.grammar.waypoints)) for s in sentences]
        return conf, absent

    def split(self, name: str) -> list[tuple[str, int]]:
        """The ``[(sentence, instruction_index), ...]`` of split ``name``."""
        if name not in self.splits:
            raise ValueError(f"split must be one of {tuple(self.splits)}, got {name!r}")
        return list(self.splits[name])

    def split_codes(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(codes (m, dim), instruction_indices (m,))`` of split ``name``'s sentences, in order."""
        pairs = self.split(name)
        codes = self.encode([s for s, _ in pairs]) if pairs else np.zeros((0, self.dim), np.float32)
        return codes, np.array([k for _, k in pairs], dtype=np.int64)

    def meaning(self, sentence: str) -> tuple[int | None, str | None]:
        """``(instruction_index, how)``: what ``sentence`` was meant as, when that is known.

        ``how`` is the split that holds the sentence (case and punctuation
        aside), or ``"grammar"`` when its noun phrases name one instruction
        (:meth:`goalmap.language.Grammar.parse`); ``(None, None)`` otherwise.
        """
        if not isinstance(sentence, str):
            raise TypeError(f"sentence must be a string, got {type(sentence).__name__}")
        key = normalise(sentence)
        for split, pairs in self.splits.items():
            for s, k in pairs:
                if normalise(s) == key:
                    return int(k), split
        k = self.grammar.parse(sentence)
        return (None, None) if k is None else (int(k), "grammar")

    def label_demos(self, demos, *, split: str = "train", per_demo: int = 1, seed: int = 0) -> Demos:
        """``demos`` labelled with sentences of ``split``: ``Demos.sentences`` and ``Demos.codes`` set.

        Each demonstration of an instruction that has sentences in ``split``
        is kept ``per_demo`` times, each time with another of its sentences
        (the demonstrations of one instruction take its sentences in turn,
        from an order drawn from ``seed``, so ``n`` demonstrations use ``n``
        different sentences when it has that many); the other demonstrations
        (held-out instructions) are dropped. Rows stay in their order.
        """
        seed = check_seed(seed)
        per_demo = check_int(per_demo, "per_demo", 1)
        try:
            idx = np.asarray(demos.instruction_indices)
        except AttributeError as exc:
            raise TypeError("demos must be a goalmap Demos (with instruction_indices)") from exc
        if idx.ndim != 1 or len(idx) != len(demos.obs):
            raise ValueError("demos.instruction_indices must have one index per demonstration")
        n = self.n_instructions
        if not np.issubdtype(idx.dtype, np.integer) or (len(idx) and not 0 <= idx.min() <= idx.max() < n):
            raise ValueError(f"demos.instruction_indices must be integers in [0, {self.n_instructions})")
        by_k: dict[int, list[str]] = {}
        for s, k in self.split(split):
            by_k.setdefault(k, []).append(s)
        order = {k: [v[i] for i in np.random.default_rng([seed, k]).permutation(len(v))] for k, v in by_k.items()}
        rows, sentences, turn = [], [], {}
        for r, k in enumerate(idx.tolist()):
            if k not in order:
                continue
            for _ in range(per_demo):
                t = turn.get(k, 0)
                rows.append(r)
                sentences.append(order[k][t % len(order[k])])
                turn[k] = t + 1
        rows = np.array(rows, dtype=np.int64)
        actions = None if getattr(demos, "actions", None) is None else np.asarray(demos.actions)[rows]
        codes = self.encode(sentences) if sentences else np.zeros((0, self.dim), np.float32)
        seen = getattr(demos, "observed", None)
        return Demos(np.asarray(demos.obs)[rows], np.asarray(demos.lengths)[rows], idx[rows], actions,
                     codes=codes, sentences=np.array(sentences, dtype=object),
                     observed=None if seen is None else np.asarray(seen)[rows])

    def __repr__(self) -> str:
        sizes = ", ".join(f"{k}={len(v)}" for k, v in self.splits.items())
        return (f"TaskLanguage(encoder={self.encoder.name!r}, projection={self.spec.projection!r}, seed={self.seed}, "
                f"{sizes})")


def _language(task) -> TaskLanguage:
    language = getattr(task, "language", None)
    if not isinstance(language, TaskLanguage):
        raise ValueError(f"task {getattr(task, 'name', task)!r} has no English instruction set: make it with "
                         f"make_task(name, instruction_set='english')")
    return language


def encode_sentences(task, sentences) -> np.ndarray:
    """The codes ``(n, dim)`` of ``sentences`` in ``task``'s English instruction set (its encoder)."""
    return _language(task).encode(sentences)


def split_codes(task, split: str) -> tuple[np.ndarray, np.ndarray]:
    """``(codes, instruction_indices)`` of one split of ``task``'s sentences (:data:`goalmap.language.SPLITS`)."""
    return _language(task).split_codes(split)


def label_demos(task, demos, *, split: str = "train", per_demo: int = 1, seed: int = 0) -> Demos:
    """``task.language.label_demos(demos, ...)``: demonstrations labelled with sentences (:class:`TaskLanguage`)."""
    return _language(task).label_demos(demos, split=split, per_demo=per_demo, seed=seed)

