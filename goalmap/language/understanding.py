"""Whether a sentence was understood: a confidence, and the sentences that name nothing here (ours).

A follower of English instructions maps *every* sentence to some goal, so
without a check it moves for "make me a sandwich" as readily as for "go to
the blue target". Two checks decide whether it should move at all:

1. **How typical the sentence is** of the instructions it was trained on,
   read from its embedding ``x`` (the encoder's, before the projection). The
   training sentences of each instruction ``k`` are modelled as a Gaussian
   with mean ``mu_k`` and one shared covariance (the linear discriminant's
   model, shrunk as the projection shrinks it, Ledoit and Wolf 2004), and all
   training sentences as one background Gaussian ``(mu_0, S_0)``. The score is
   minus the *relative Mahalanobis distance* (Ren et al. 2021),
   ``-(min_k d_k(x) - d_0(x))``: how much nearer an instruction's sentences
   ``x`` lies than sentences in general do, which discounts what every
   English sentence of the task shares.
2. **Names that the arena does not have**: a label such as ``T9`` or ``W4``
   (the arenas label their targets ``T0``, ``T1``, ... and waypoints ``W0``,
   ...) refers to nothing, whatever the embedding says.

The **confidence** is the score's rank among those of held-out sentences of
the task: the share of the *calibration* sentences (every other sentence of
each held-out split, paraphrases, new words and compositions, which training
never sees; the others are kept for measuring, :func:`calibration_sentences`)
that score at or below it. A confidence of 0.05 means the sentence is less
typical than 95% of held-out sentences. (Calibrated on paraphrases alone,
it refused most sentences with held-out words, which are less typical still:
the calibration took every held-out split after that was seen.) A follower
refuses a sentence whose confidence is below its ``min_confidence``
(:data:`MIN_CONFIDENCE` by default, set before any measurement) or that names
something absent, and says why.

:data:`NO_TARGET` holds sentences that name no target of an arena (requests,
questions, nonsense, other objects, targets that are not there), split the
same way into a half for calibration and a half for measuring
(:func:`no_target_sentences`).
"""

from __future__ import annotations

import re

import numpy as np

from goalmap.language.projection import ledoit_wolf_shrinkage

__all__ = ["MIN_CONFIDENCE", "NO_TARGET", "Understanding", "absent_names", "calibration_half", "calibration_sentences",
           "measured_sentences", "no_target_sentences"]

#: The default least confidence a follower acts on: refuse what is less typical than 95% of held-out sentences.
MIN_CONFIDENCE = 0.05

#: Sentences that name no target of either arena, by kind (ours; neither split is used to fit anything).
NO_TARGET = {
    "request": ["make me a sandwich", "open the fridge", "play some music", "turn off the lights",
                "call my mother", "sell my shares", "write a poem about cats", "bring me the remote",
                "translate this into French", "book a table for two", "water the plants", "send an email to Bob"],
    "question": ["what time is it?", "how are you today?", "why is the sky blue?", "what is your name?",
                 "is it raining?", "where are my keys?", "how far is Paris?", "can you swim?"],
    "nonsense": ["purple monkey dishwasher", "colorless green ideas sleep furiously", "asdf qwerty",
                 "banana keyboard horizon", "the weather is nice", "I am hungry", "hello", "count to ten",
                 "tell me a joke", "sing a song", "dance", "the cat sat on the mat"],
    "other object": ["pick up the red cup", "go to the kitchen", "fly to the moon", "find the yellow square",
                     "reach the orange hexagon", "go to the purple star", "reach the green triangle",
                     "climb the stairs", "open the door on the left", "push the big box"],
    "absent target": ["go to target T9", "reach circle T7, please", "head to T12", "go to the sixth target",
                      "reach the target behind the wall", "pass W7 and then reach T8",
                      "go to the target outside the arena", "reach the tenth circle"],
}


def calibration_half(items: list) -> tuple[list, list]:
    """``(calibration, measured)``: every other item from the first, and the rest (a fixed rule, no draw)."""
    return list(items[0::2]), list(items[1::2])


def calibration_sentences(splits: dict) -> list[tuple[str, int]]:
    """The calibration sentences of a task's ``splits`` (:attr:`goalmap.language.TaskLanguage.splits`): the
    calibration half (:func:`calibration_half`) of every held-out split, in the splits' order."""
    return [pair for name, pairs in splits.items() if name != "train" for pair in calibration_half(pairs)[0]]


def measured_sentences(splits: dict) -> dict:
    """``split -> [(sentence, instruction), ...]``: the other half of each held-out split, kept for measuring."""
    return {name: calibration_half(pairs)[1] for name, pairs in splits.items() if name != "train"}


def no_target_sentences(half: str | None = None) -> list[tuple[str, str]]:
    """``[(sentence, kind), ...]`` of :data:`NO_TARGET`: all, or one half of each kind (``"calibration"`` or
    ``"measured"``, :func:`calibration_half`)."""
    if half not in (None, "calibration", "measured"):
        raise ValueError(f"half must be None, 'calibration' or 'measured', got {half!r}")
    out = []
    for kind, sentences in NO_TARGET.items():
        part = sentences if half is None else calibration_half(sentences)[half == "measured"]
        out += [(s, kind) for s in part]
    return out


_LABEL = re.compile(r"\b([tw])(\d+)\b", re.IGNORECASE)


def absent_names(sentence: str, n_targets: int, n_waypoints: int) -> list[str]:
    """The labels ``sentence`` uses that its arena does not have (``T<i>`` with ``i >= n_targets``, ``W<i>``
    with ``i >= n_waypoints``), in order; empty when it names none or only present ones."""
    if not isinstance(sentence, str):
        raise TypeError(f"sentence must be a string, got {type(sentence).__name__}")
    out = []
    for letter, number in _LABEL.findall(sentence):
        count = n_targets if letter.lower() == "t" else n_waypoints
        if int(number) >= count:
            out.append(f"{letter.upper()}{int(number)}")
    return out


def _precision(residuals: np.ndarray) -> np.ndarray:
    """The inverse of the Ledoit-Wolf shrunk covariance of centred ``residuals``."""
    n, d = residuals.shape
    a = ledoit_wolf_shrinkage(residuals)
    s = residuals.T @ residuals / n
    s = (1.0 - a) * s + a * (np.trace(s) / d) * np.eye(d)
    s += 1e-9 * (np.trace(s) / d or 1.0) * np.eye(d)
    return np.linalg.inv(s)


class Understanding:
    """How typical a sentence's embedding is of the training instructions (see the module docstring).

    Build one with :meth:`fit`; :meth:`score` and :meth:`confidence` read embeddings.
    """

    def __init__(self, means, precision, centre, background, calibration):
        self.means = np.asarray(means, dtype=np.float64)
        """``(k, d)``: the mean embedding of each instruction's training sentences."""
        self.precision = np.asarray(precision, dtype=np.float64)
        """``(d, d)``: the inverse of their shared (shrunk) covariance."""
        self.centre = np.asarray(centre, dtype=np.float64)
        """``(d,)``: the mean of all training sentences."""
        self.background = np.asarray(background, dtype=np.float64)
        """``(d, d)``: the inverse of their (shrunk) covariance."""
        self.calibration = np.sort(np.asarray(calibration, dtype=np.float64))
        """The scores of the calibration sentences, sorted: what a confidence is the rank among."""
        d = self.means.shape[1] if self.means.ndim == 2 else -1
        if (d < 1 or self.precision.shape != (d, d) or self.centre.shape != (d,) or self.background.shape != (d, d)
                or self.calibration.ndim != 1 or len(self.calibration) < 1):
            raise ValueError("an Understanding needs (k, d) means, (d, d) precisions, a (d,) centre and at least one "
                             "calibration score")

    @classmethod
    def fit(cls, embeddings, labels, calibration_embeddings) -> "Understanding":
        """Fit on the training sentences' ``embeddings`` ``(n, d)`` and their instructions ``labels`` ``(n,)``;
        calibrate on ``calibration_embeddings`` ``(m, d)`` of held-out sentences. Deterministic."""
        x = np.asarray(embeddings, dtype=np.float64)
        y = np.asarray(labels)
        if x.ndim != 2 or len(x) < 3 or not np.all(np.isfinite(x)):
            raise ValueError(f"embeddings must be a finite (n, d) array with n >= 3, got shape {x.shape}")
        if y.shape != (len(x),) or not np.issubdtype(y.dtype, np.integer):
            raise ValueError(f"labels must be ({len(x)},) integers, got shape {y.shape} and dtype {y.dtype}")
        classes, inverse = np.unique(y, return_inverse=True)
        if len(classes) < 2:
            raise ValueError(f"labels must name at least 2 instructions, got {len(classes)}")
        means = np.stack([x[inverse == c].mean(axis=0) for c in range(len(classes))])
        centre = x.mean(axis=0)
        out = cls(means, _precision(x - means[inverse]), centre, _precision(x - centre), [0.0])
        cal = np.asarray(calibration_embeddings, dtype=np.float64)
        if cal.ndim != 2 or len(cal) < 1 or cal.shape[1] != x.shape[1]:
            raise ValueError(f"calibration_embeddings must be (m, {x.shape[1]}) with m >= 1, got shape {cal.shape}")
        out.calibration = np.sort(out.score(cal))
        return out

    def score(self, embeddings) -> np.ndarray:
        """``(n,)``: minus the relative Mahalanobis distance of each embedding (higher: more typical)."""
        e = np.asarray(embeddings, dtype=np.float64)
        if e.ndim != 2 or e.shape[1] != self.means.shape[1]:
            raise ValueError(f"embeddings must have shape (n, {self.means.shape[1]}), got {e.shape}")
        nearest = np.min([np.einsum("ij,jk,ik->i", e - m, self.precision, e - m) for m in self.means], axis=0)
        general = np.einsum("ij,jk,ik->i", e - self.centre, self.background, e - self.centre)
        return -(nearest - general)

    def confidence(self, embeddings) -> np.ndarray:
        """``(n,)`` in ``[0, 1]``: the share of calibration sentences scoring at or below each embedding."""
        s = self.score(embeddings)
        return np.searchsorted(self.calibration, s, side="right") / len(self.calibration)

    def state(self) -> dict:
        """A JSON-ready dict (:meth:`from_state` reads it back)."""
        return {"means": self.means.tolist(), "precision": self.precision.tolist(), "centre": self.centre.tolist(),
                "background": self.background.tolist(), "calibration": self.calibration.tolist()}

    @classmethod
    def from_state(cls, state: dict) -> "Understanding":
        """The :class:`Understanding` :meth:`state` describes."""
        try:
            return cls(state["means"], state["precision"], state["centre"], state["background"], state["calibration"])
        except KeyError as exc:
            raise ValueError(f"not the state of an Understanding: no {exc}") from exc

    def __repr__(self) -> str:
        return (f"Understanding({self.means.shape[0]} instructions, {self.means.shape[1]}-D, "
                f"{len(self.calibration)} calibration sentences)")
