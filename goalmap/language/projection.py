"""The instruction projection (ours): a linear map of sentence embeddings onto what tells instructions apart.

A sentence encoder's embedding holds more of a sentence's *frame*
(``"could you ... please?"``) than of the target it names, and ``Dist_phi``
trained on raw embeddings learns the frames: it follows the training
sentences and fails on new ones. The projection keeps what the
demonstrations' own supervision tells apart. It is fitted on the training
sentences only, with the instruction each one describes (the labels the
demonstrations carry anyway), by linear discriminant analysis with shrinkage:

1. the *within-instruction* scatter ``S_w`` of the training embeddings (how
   sentences of one instruction differ: frames, verbs, ways of naming) is
   shrunk towards a multiple of the identity, ``(1 - a) S_w + a tr(S_w)/d I``,
   with the Ledoit-Wolf shrinkage ``a`` computed from the same residuals (no
   setting to tune; :func:`ledoit_wolf_shrinkage`), or a given one;
2. the *between-instruction* scatter ``S_b`` of the instructions' mean
   embeddings is taken;
3. the code of an embedding ``x`` is ``(x - m) V``, ``V`` the ``k - 1``
   leading solutions of ``S_b v = l S_w v`` (``k`` instructions), so that
   directions in which sentences of one instruction vary are whitened away
   and the rest is read along the directions that separate instructions;
   ``V`` is scaled so that the instructions' mean codes lie at root mean
   square distance 1 from their centre, and each direction's sign is fixed
   (its largest weight positive), so a fit is the same on every machine.

With *factors* (``labels`` of shape ``(n, f)``), one such block is fitted per
factor and the blocks are concatenated: a trajectory instruction is a
(waypoint, target) pair, and a block for the waypoint and one for the target
give a pair never trained on (the composition split) the code of its parts,
as the one-hot codes do (a waypoint's one-hot beside a target's). A goal
task's instruction is its target: one block, ``k - 1 = 4`` dimensions on
the default layouts.

The projection alone leaves a new sentence far outside the tight cluster of
its instruction's training sentences (on masspoint-goal a paraphrase lies
about five times the training spread from its instruction's mean, though
nearer it than any other), where ``Dist_phi``, trained on those clusters
only, has learnt nothing. The *posterior code* (``mode="posterior"``, the
default) reads the projection as the Gaussian model LDA is: each block's
values are equally likely a priori, with an isotropic within-value variance
``s^2`` (the training sentences' pooled, per dimension), and the code is the
posterior mean of the block's value codes, ``sum_k p_k mu_k`` with
``p_k ~ exp(-||z - mu_k||^2 / 2 s^2)``. A training sentence's code is, up to
rounding, its instruction's; a held-out one's is its most probable
instruction's, or a mixture where the sentence is ambiguous; a composition
sentence's blocks each take their own value. ``mode="linear"`` keeps the
projected embedding.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

from goalmap.core.checks import check_number

__all__ = ["MODES", "InstructionProjection", "ledoit_wolf_shrinkage"]

#: What a code is: ``"posterior"`` (the posterior mean of the values' codes, per block) or ``"linear"``.
MODES = ("posterior", "linear")


def ledoit_wolf_shrinkage(residuals) -> float:
    """The Ledoit-Wolf (2004) shrinkage of the covariance of centred ``residuals`` ``(n, d)``, in ``[0, 1]``.

    The weight ``a`` of ``tr(S)/d I`` in ``(1 - a) S + a tr(S)/d I`` that
    minimises the expected squared error of the estimate (the formula of
    scikit-learn's ``ledoit_wolf_shrinkage`` with ``assume_centered=True``).
    """
    x = np.asarray(residuals, dtype=np.float64)
    if x.ndim != 2 or len(x) < 2 or not np.all(np.isfinite(x)):
        raise ValueError(f"residuals must be a finite (n, d) array with n >= 2, got shape {x.shape}")
    n, d = x.shape
    x2 = x**2
    trace = x2.sum(axis=0) / n
    mu = trace.sum() / d
    beta_ = float((x2.T @ x2).sum())
    delta_ = float(((x.T @ x) ** 2).sum()) / n**2
    beta = (beta_ / n - delta_) / (d * n)
    delta = (delta_ - 2.0 * mu * trace.sum() + d * mu**2) / d
    beta = min(beta, delta)
    return 0.0 if beta <= 0 or delta <= 0 else float(beta / delta)


def _block(x: np.ndarray, labels: np.ndarray, shrinkage: float | None):
    """One LDA block: ``(weights (d, k - 1), offset (k - 1,), shrinkage used, value means (k, k - 1),
    within-value variance per dimension)``."""
    classes, inverse = np.unique(labels, return_inverse=True)
    k, d = len(classes), x.shape[1]
    if k < 2:
        raise ValueError(f"labels must name at least 2 different instructions (or factor values), got {k}")
    means = np.stack([x[inverse == c].mean(axis=0) for c in range(k)])
    resid = x - means[inverse]
    a = ledoit_wolf_shrinkage(resid) if shrinkage is None else shrinkage
    sw = resid.T @ resid / len(x)
    sw = (1.0 - a) * sw + a * (np.trace(sw) / d) * np.eye(d)
    sw += 1e-9 * (np.trace(sw) / d or 1.0) * np.eye(d)  # full rank even with no spread at all
    centre = means.mean(axis=0)
    between = means - centre
    sb = between.T @ between / k
    _, vectors = linalg.eigh(sb, sw)  # ascending eigenvalues, V^T S_w V = I
    v = vectors[:, ::-1][:, : k - 1].copy()
    signs = np.sign(v[np.argmax(np.abs(v), axis=0), np.arange(v.shape[1])])
    v *= np.where(signs == 0, 1.0, signs)
    spread = np.sqrt(np.mean(np.sum((between @ v) ** 2, axis=1)))
    v /= spread if spread > 0 else 1.0
    var = float(np.mean((resid @ v) ** 2))
    return v, centre @ v, float(a), between @ v, max(var, 1e-12)


class InstructionProjection:
    """A fitted projection ``x -> x W - b`` of sentence embeddings (see the module docstring).

    Build one with :meth:`fit`; apply it with :meth:`transform` (or call it).
    """

    def __init__(self, weights, offset, shrinkage=(), blocks=(), *, means=(), variances=(), mode="posterior"):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self.mode = mode
        """``"posterior"``: :meth:`transform` gives the posterior code; ``"linear"``: the projection."""
        self.weights = np.asarray(weights, dtype=np.float64)
        """``(d, m)``: the embedding size ``d`` to the code size ``m``."""
        self.offset = np.asarray(offset, dtype=np.float64)
        """``(m,)``: subtracted after the product."""
        if self.weights.ndim != 2 or self.offset.shape != (self.weights.shape[1],):
            raise ValueError(f"weights must be (d, m) and offset (m,), got {self.weights.shape} and "
                             f"{self.offset.shape}")
        self.shrinkage = tuple(float(a) for a in shrinkage)
        """The shrinkage of each block (Ledoit-Wolf's unless one was given)."""
        self.blocks = tuple(int(b) for b in blocks) or (self.weights.shape[1],)
        """The size of each factor's block, in order."""
        if sum(self.blocks) != self.weights.shape[1]:
            raise ValueError(f"blocks must add up to the code size {self.weights.shape[1]}, got {self.blocks}")
        self.means = tuple(np.asarray(m, dtype=np.float64) for m in means)
        """Per block, ``(values, block size)``: the projected mean of each value's training sentences."""
        self.variances = tuple(float(v) for v in variances)
        """Per block, the training sentences' variance about their value's mean, per dimension."""
        if mode == "posterior" and (len(self.means) != len(self.blocks) or len(self.variances) != len(self.blocks)
                                    or any(m.ndim != 2 or m.shape[1] != b for m, b in zip(self.means, self.blocks))):
            raise ValueError("a posterior projection needs each block's value means and variance")

    @classmethod
    def fit(cls, embeddings, labels, *, shrinkage: float | None = None,
            mode: str = "posterior") -> "InstructionProjection":
        """Fit on ``embeddings`` ``(n, d)`` of training sentences and their ``labels``.

        ``labels`` ``(n,)``: the instruction of each sentence; ``(n, f)``: its
        value of each of ``f`` factors (a block each). ``shrinkage`` in
        ``[0, 1]``, or ``None`` for Ledoit-Wolf's; ``mode`` one of
        :data:`MODES`. Deterministic.
        """
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        try:
            x = np.asarray(embeddings, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"embeddings must be a numeric (n, d) array, got {type(embeddings).__name__}") from exc
        if x.ndim != 2 or len(x) < 2 or not np.all(np.isfinite(x)):
            raise ValueError(f"embeddings must be a finite (n, d) array with n >= 2, got shape {x.shape}")
        lab = np.asarray(labels)
        if lab.ndim == 1:
            lab = lab[:, None]
        if lab.ndim != 2 or len(lab) != len(x) or lab.shape[1] < 1:
            raise ValueError(f"labels must have shape ({len(x)},) or ({len(x)}, f), got {np.shape(labels)}")
        if lab.size and not np.issubdtype(lab.dtype, np.integer):
            raise TypeError(f"labels must be integers, got dtype {lab.dtype}")
        if shrinkage is not None:
            shrinkage = check_number(shrinkage, "shrinkage")
            if not 0 <= shrinkage <= 1:
                raise ValueError(f"shrinkage must lie in [0, 1] (or be None: Ledoit-Wolf's), got {shrinkage}")
        parts = [_block(x, lab[:, f], shrinkage) for f in range(lab.shape[1])]
        return cls(np.concatenate([p[0] for p in parts], axis=1), np.concatenate([p[1] for p in parts]),
                   [p[2] for p in parts], [p[0].shape[1] for p in parts], means=[p[3] for p in parts],
                   variances=[p[4] for p in parts], mode=mode)

    @property
    def in_dim(self) -> int:
        """Size of an embedding."""
        return int(self.weights.shape[0])

    @property
    def dim(self) -> int:
        """Size of a projected code."""
        return int(self.weights.shape[1])

    def project(self, embeddings) -> np.ndarray:
        """``(n, dim)`` float64: the linear projection ``x W - b`` of ``embeddings`` ``(n, in_dim)``."""
        try:
            x = np.asarray(embeddings, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"embeddings must be a numeric (n, {self.in_dim}) array") from exc
        if x.ndim != 2 or x.shape[1] != self.in_dim or not np.all(np.isfinite(x)):
            raise ValueError(f"embeddings must be a finite array of shape (n, {self.in_dim}), got {x.shape}")
        return x @ self.weights - self.offset

    def posteriors(self, embeddings) -> list[np.ndarray]:
        """Per block, ``(n, values)``: the probability of each value of its factor (see the module docstring)."""
        if not self.means:
            raise ValueError("this projection holds no value means (a linear projection read from an old state)")
        z, out, start = self.project(embeddings), [], 0
        for means, var, size in zip(self.means, self.variances, self.blocks):
            zb = z[:, start:start + size]
            start += size
            logits = -((zb[:, None] - means[None]) ** 2).sum(axis=-1) / (2.0 * var)
            logits -= logits.max(axis=1, keepdims=True)
            p = np.exp(logits)
            out.append(p / p.sum(axis=1, keepdims=True))
        return out

    def transform(self, embeddings) -> np.ndarray:
        """``(n, dim)`` float32 codes of ``embeddings`` ``(n, in_dim)``: posterior (by default) or linear."""
        if self.mode == "linear":
            return self.project(embeddings).astype(np.float32)
        return np.concatenate([p @ m for p, m in zip(self.posteriors(embeddings), self.means)],
                              axis=1).astype(np.float32)

    __call__ = transform

    def state(self) -> dict:
        """A JSON-ready dict (:meth:`from_state` reads it back)."""
        return {"weights": self.weights.tolist(), "offset": self.offset.tolist(), "shrinkage": list(self.shrinkage),
                "blocks": list(self.blocks), "means": [m.tolist() for m in self.means],
                "variances": list(self.variances), "mode": self.mode}

    @classmethod
    def from_state(cls, state: dict) -> "InstructionProjection":
        """The projection :meth:`state` describes."""
        return cls(state["weights"], state["offset"], state.get("shrinkage", ()), state.get("blocks", ()),
                   means=state.get("means", ()), variances=state.get("variances", ()),
                   mode=state.get("mode", "linear"))

    def __repr__(self) -> str:
        return (f"InstructionProjection({self.in_dim} -> {self.dim}, mode={self.mode!r}, blocks={list(self.blocks)}, "
                f"shrinkage={[round(a, 3) for a in self.shrinkage]})")
