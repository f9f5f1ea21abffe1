"""Robust evaluation (ours, beyond the paper): every method's final policies, from perturbed starts.

The paper scores each instruction with one episode from the arena's fixed
start, and so do the curves of every experiment here (the primary protocol).
One episode from one start hides what the paper expects of behaviour
cloning, poor coverage of the states away from the demonstrations, and lets
one lucky or unlucky episode decide an instruction. At each experiment's
final budget every method's policies are therefore also run from perturbed
starts (:class:`PerturbedStarts`): ``episodes`` episodes per instruction, each
started with uniform noise of half-width ``start_noise`` on the arena's start
(MassPoint: position, in arena units, and heading, in radians; Reacher: both
joint angles, in radians), from fixed seeds. The result, stored beside the
final point of a run's curve (``"perturbed"``), is the mean score and the
success rate over all those episodes, and per instruction the mean score.

The start noise is ours: 0.1 moves MassPoint's start by up to a tenth of
the arena's half-width, and the Reacher's fingertip by up to about 0.03
(the arm is 0.21 long), beyond its success threshold of 0.02.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["PerturbedStarts", "perturbed_actor", "perturbed_params", "robustness_table"]


@dataclass(frozen=True)
class PerturbedStarts:
    """The protocol of the robust evaluation (all ours)."""

    start_noise: float = 0.1
    """Half-width of the uniform noise on the arena's start (see the module docstring)."""
    episodes: int = 10
    """Episodes per instruction."""
    seed: int = 10_000
    """Seed of the starts (plus the run's seed): every method of a run sees starts from the same seed."""

    def __post_init__(self):
        if not (isinstance(self.episodes, int) and not isinstance(self.episodes, bool) and self.episodes >= 1):
            raise ValueError(f"episodes must be a positive int, got {self.episodes!r}")
        if not (isinstance(self.start_noise, (int, float)) and self.start_noise > 0):
            raise ValueError(f"start_noise must be a positive number, got {self.start_noise!r}")

    def to_dict(self) -> dict:
        """The settings as a JSON-ready dict."""
        return asdict(self)


def _summary(task, scores: np.ndarray, protocol: PerturbedStarts) -> dict:
    """``scores`` ``(n_codes, episodes)`` as the record stores them (a code: an instruction, or a sentence)."""
    return {**protocol.to_dict(), "score": float(scores.mean()), "success": float(task.success(scores).mean()),
            "scores": scores.mean(axis=1).tolist(),
            "instruction_success": task.success(scores).mean(axis=1).tolist()}


def _meant(task, instruction_indices) -> np.ndarray:
    return np.arange(task.n_instructions) if instruction_indices is None \
        else np.asarray(instruction_indices, dtype=np.int64)


def perturbed_params(task, params, protocol: PerturbedStarts, seed: int = 0, *, instruction_indices=None) -> dict:
    """Ours (or any open-loop choice of controllers): ``params`` ``(n_instructions, param_dim)``, one
    controller per instruction, rolled out ``protocol.episodes`` times each from perturbed starts.

    With ``instruction_indices`` ``(m,)``, ``params`` is ``(m, param_dim)``: the controllers chosen for
    ``m`` codes (sentences, say), each scored against the instruction it was meant as."""
    noisy = task.with_start_noise(protocol.start_noise)
    E, meant = protocol.episodes, _meant(task, instruction_indices)
    params = np.asarray(params, dtype=np.float64)
    if len(params) != len(meant):
        raise ValueError(f"params must hold one controller per instruction meant ({len(meant)}), got {len(params)}")
    traj = noisy.rollout(np.repeat(params, E, axis=0), seed=protocol.seed + seed)
    return _summary(task, noisy.score(traj, np.repeat(meant, E)).reshape(len(meant), E), protocol)


def perturbed_actor(task, act, protocol: PerturbedStarts, seed: int = 0, *, code_dim=None, codes=None,
                    instruction_indices=None) -> dict:
    """A baseline's closed-loop policy ``act`` (PPO's or BC's), ``protocol.episodes`` episodes per
    instruction from perturbed starts; with ``codes`` ``(m, code_dim)`` and ``instruction_indices``
    ``(m,)``, per code instead, each episode observing its code and scored as the instruction it means."""
    from goalmap.baselines.wrapper import rollout_instructions

    noisy = task.with_start_noise(protocol.start_noise)
    E, meant = protocol.episodes, _meant(task, instruction_indices)
    if (codes is None) != (instruction_indices is None):
        raise ValueError("codes and instruction_indices go together: give both or neither")
    n = len(meant)
    seeds = protocol.seed + seed * 100_003 + np.arange(n * E)
    traj = rollout_instructions(noisy, act, np.repeat(meant, E), code_dim=code_dim, seeds=seeds,
                                codes=None if codes is None else np.repeat(np.asarray(codes), E, axis=0))
    return _summary(task, noisy.score(traj, np.repeat(meant, E)).reshape(n, E), protocol)


def robustness_table(records: list) -> list[dict]:
    """Per (experiment, task, method) of ``records`` whose final point holds a robust evaluation: the final
    budget's mean score and success rate from the fixed start and from perturbed starts, over seeds.

    Rows: ``{"experiment", "task", "method", "split", "n", "steps", "fixed", "fixed_success", "perturbed",
    "perturbed_success", "fixed_interval", "perturbed_interval"}`` (intervals: 95%, the percentile bootstrap over seeds, :func:`goalmap.experiments.judging.interval`). An
    English run's robust evaluation follows the sentences of one split (``split``, L1's paraphrases),
    and its fixed-start numbers are then that split's; ``split`` is ``None`` for instructions.
    """
    from goalmap.experiments.judging import interval

    groups = {}
    for r in records:
        last = r["curve"][-1]
        if "perturbed" in last:
            split = last["perturbed"].get("split")
            fixed = last if split is None else last["splits"][split]  # the same sentences from the fixed start
            groups.setdefault((r["experiment"], r["task"], r["method"], split), []).append((fixed, last))
    rows = []
    for (experiment, task, method, split), pairs in sorted(groups.items(), key=lambda kv: (*kv[0][:3], kv[0][3] or "")):
        points = [last for _, last in pairs]
        fixed = [f["score"] for f, _ in pairs]
        pert = [p["perturbed"]["score"] for p in points]
        rows.append({"experiment": experiment, "task": task, "method": method, "split": split, "n": len(points),
                     "steps": points[0]["steps"], "fixed": float(np.mean(fixed)),
                     "fixed_success": float(np.mean([f["success"] for f, _ in pairs])),
                     "perturbed": float(np.mean(pert)),
                     "perturbed_success": float(np.mean([p["perturbed"]["success"] for p in points])),
                     "fixed_interval": interval(fixed)[1:], "perturbed_interval": interval(pert)[1:]})
    return rows

