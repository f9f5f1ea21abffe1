"""The Goal Exploration Process (paper sections 2.1 and 3.3.1) and its metrics.

GEP (Forestier et al., 2017) fills the buffer ``Z`` of goal-policy pairs
without reward and without action labels:

1. **Bootstrap.** Draw ``N_b`` controllers with parameters ``~ U[-1, 1]``,
   roll them out, store (goal reached, parameters, trajectory).
2. **Random goal exploration.** Repeat: sample a goal ``g`` uniformly in the
   goal space, take the stored controller whose goal is nearest ``g``
   (k-nearest neighbours, ``k = 1``), add Gaussian parameter-space noise
   ``N(0, sigma^2)`` (Colas et al., 2018), roll it out, store what it reached.

A trajectory's goal is ``task.goals(traj)``: ``o_T`` (goal task) or
``(o_mid, o_T)`` (trajectory task). Step 2 runs ``batch_size`` candidates per
round, all chosen against the buffer as it stood at the start of the round,
and rolls them out in one batched ``task.rollout`` call (ours: the paper runs
one at a time; a round of ``B`` is the same process with a buffer up to ``B``
entries stale).

Budget rule (ours): the budget counts environment steps exactly and is never
exceeded. A round's candidates are rolled out together; the longest prefix of
them (in candidate order) whose cumulative steps fit in what is left of the
budget is stored and counted, and the run ends at the first candidate that
does not fit (the rest of that round are discarded, as if never run: their
simulation changes nothing stored). So ``buffer.steps == buffer.lengths.sum()
<= budget_steps`` and ``budget_steps - buffer.steps < task.max_steps``. The
random draws of a round never depend on the budget, so a run with a smaller
budget is exactly the head of a run with a larger one
(:meth:`Buffer.head`).

The line numbers in the loop's comments are those of the GEP pseudo-code in
the book's chapter 2 (``notebooks/02_goal_exploration.md``), written from the
paper's prose (it has no pseudo-code of its own).

Exploration metrics (the book, chapter 2): :func:`coverage`, the fraction of a
20 x 20 grid over the goal bounds holding a goal, and :func:`diversity`, the
mean distance of each goal to its 3 nearest neighbours.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, replace

import numpy as np
from scipy.spatial import cKDTree
from tqdm import tqdm  # text bars: tqdm.auto warns in notebooks without ipywidgets

from goalmap.core.boxes import as_bounds
from goalmap.core.checks import check_bool, check_number
from goalmap.core.checks import check_int as _check_int
from goalmap.core.timing import phase
from goalmap.method.buffer import Buffer
from goalmap.method.goal_spaces import point_features
from goalmap.tasks.kinds import kind_spec

METHODS = ("gep", "random")



@dataclass(frozen=True)
class GEPConfig:
    """Settings of the Goal Exploration Process (all ours unless said otherwise)."""

    n_bootstrap: int = 32
    """Controllers drawn ``~ U[param_low, param_high]`` in the bootstrap stage, ``N_b``."""
    batch_size: int = 32
    """Candidates rolled out together in one round (one batched ``task.rollout`` call)."""
    noise: float = 0.1
    """Standard deviation ``sigma`` of the Gaussian parameter-space noise (ours: 0.1; the ablation compares 0.01 and 0.5)."""
    k: int = 1
    """Nearest buffer goals per sampled goal, one drawn uniformly (paper: k-nearest neighbour; ours: ``k = 1``)."""
    param_low: float = -1.0
    """Lower bound of the uniform bootstrap distribution (paper: ``U[-1, 1]``)."""
    param_high: float = 1.0
    """Upper bound of the uniform bootstrap distribution."""
    clip: bool = False
    """Clip perturbed parameters to ``[param_low, param_high]`` (off: the paper only adds noise)."""
    focus_fraction: float = 0.0
    """Concurrent training (paper section 3.1; the rule is ours): the fraction of each round's sampled
    goals taken from the ``focus_goals`` given to :func:`explore` (the demonstrations' goals) instead
    of uniformly from the goal bounds, steering exploration towards what the instructions need. 0:
    the uniform GEP of the paper's section 3.3.1."""
    focus_points: int = 0
    """How a focus target is matched (ours): 0, by the task's goal (``focus_goals`` are goals); ``K > 0``, by
    ``K`` points equally spaced in time (:func:`goalmap.method.goal_spaces.point_features` of the demonstrations,
    ``(m, 2K)``): the controller perturbed is the stored one whose trajectory is most like a demonstration's."""
    focus_noise: float | None = None
    """``sigma`` of the focused candidates' noise (ours; smaller: a finer local search); ``None``: :attr:`noise`."""

    def __post_init__(self):
        _check_int(self.n_bootstrap, "n_bootstrap", 1)
        _check_int(self.batch_size, "batch_size", 1)
        _check_int(self.k, "k", 1)
        for name in ("noise", "param_low", "param_high"):
            check_number(getattr(self, name), name)
        if self.noise < 0:
            raise ValueError(f"noise must be >= 0, got {self.noise}")
        if not self.param_low < self.param_high:
            raise ValueError(f"param_low must be below param_high, got {self.param_low} and {self.param_high}")
        check_bool(self.clip, "clip")
        if not 0.0 <= check_number(self.focus_fraction, "focus_fraction") <= 1.0:
            raise ValueError(f"focus_fraction must lie in [0, 1], got {self.focus_fraction}")
        _check_int(self.focus_points, "focus_points", 0)
        if self.focus_noise is not None and check_number(self.focus_noise, "focus_noise") < 0:
            raise ValueError(f"focus_noise must be >= 0 or None, got {self.focus_noise}")

    @classmethod
    def for_task(cls, task, **fields) -> "GEPConfig":
        """The method's exploration of ``task`` (its kind's record, :data:`goalmap.tasks.kinds.KIND_SPECS`),
        ``fields`` over it."""
        return cls(**{**dict(kind_spec(task.kind).exploration), **fields})

    def focus_of(self, task, demos) -> np.ndarray | None:
        """The ``focus_goals`` this config explores towards, from ``demos``: their goals, or their
        :func:`~goalmap.method.goal_spaces.point_features` with :attr:`focus_points`; ``None`` without focus."""
        if not self.focus_fraction:
            return None
        if demos is None:
            raise ValueError("focus_fraction > 0 needs demos (the demonstrations to explore towards)")
        return point_features(demos.trajectories(), self.focus_points) if self.focus_points else task.goals(demos)

    def to_dict(self) -> dict:
        """The settings as a JSON-ready dict, as a run records them: ``focus_points`` and ``focus_noise``
        only when used (they came later; runs without them keep the ids they had)."""
        out = asdict(self)
        if not out["focus_points"]:
            del out["focus_points"]
        if out["focus_noise"] is None:
            del out["focus_noise"]
        return out


def _nearest_rows(points: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """Index of the row of ``points`` nearest (Euclidean) each row of ``queries`` (first on ties)."""
    d2 = (points**2).sum(axis=1)[None, :] - 2.0 * queries @ points.T
    return d2.argmin(axis=1)


def _fit_prefix(lengths: np.ndarray, remaining: int) -> int:
    """How many leading candidates fit in ``remaining`` steps (the budget rule)."""
    return int(np.searchsorted(np.cumsum(lengths), remaining, side="right"))


@phase("exploration")
def _run(task, budget_steps, config: GEPConfig, seed, method: str, progress: bool, focus_goals=None) -> Buffer:
    """The exploration loop shared by :func:`explore` and :func:`random_search`."""
    budget_steps = _check_int(budget_steps, "budget_steps", 1)
    seed = _check_int(seed, "seed", 0)
    if not isinstance(config, GEPConfig):
        raise TypeError(f"config must be a GEPConfig or None, got {type(config).__name__}")
    rng = np.random.default_rng(seed)
    P, B = task.param_dim, config.batch_size
    record = {
        "method": method, "budget_steps": budget_steps, "seed": seed,
        **{k: v.item() if isinstance(v, np.generic) else v for k, v in asdict(config).items()},
        "phase": bool(task.policy.phase), "hidden": task.policy.hidden, "action_space": task.action_space,
    }
    buffer = Buffer(task.name, np.zeros((0, task.goal_dim)), np.zeros((0, P)),
                    np.zeros((0, task.max_steps + 1, 2), np.float32), np.zeros(0, np.int64), 0, record)
    low_g, high_g = (np.asarray(b, dtype=np.float64) for b in task.goal_bounds)
    shapes = []  # point features of the stored trajectories, when focus targets are matched by shape
    bar = tqdm(total=budget_steps, disable=not progress, unit="step", desc=f"{method} {task.name}")

    def run_round(candidates) -> bool:
        """Roll out ``candidates``, store those that fit; False once the budget is spent."""
        traj = task.rollout(candidates)  # lines 4 and 10: one batched rollout
        n_fit = _fit_prefix(traj.lengths, budget_steps - buffer.steps)
        if n_fit < len(candidates):
            traj = traj.subset(slice(0, n_fit))
        buffer.add(task.goals(traj), candidates[:n_fit], traj)  # lines 4 and 11: store (g(tau), theta, tau)
        if config.focus_points:
            shapes.append(point_features(traj, config.focus_points))
        bar.update(int(traj.lengths.sum()))
        if n_fit < len(candidates) and buffer.steps < budget_steps:  # spent: the bar ends where the buffer does
            bar.total = buffer.steps
            bar.set_postfix_str(f"budget spent: {budget_steps - buffer.steps} steps left, fewer than the next "
                                f"episode takes")
            bar.refresh()
        return n_fit == len(candidates)

    try:
        if method == "random":
            while run_round(task.policy.sample(B, rng, config.param_low, config.param_high)):
                pass
            return buffer
        # Bootstrap stage (pseudo-code lines 2-4): N_b controllers, theta ~ U[-1, 1]
        boot = task.policy.sample(config.n_bootstrap, rng, config.param_low, config.param_high)
        for start in range(0, len(boot), B):
            if not run_round(boot[start: start + B]):
                return buffer
        # Random goal exploration (lines 5-11), B candidates per round
        n_focus = int(round(config.focus_fraction * B)) if focus_goals is not None else 0
        while True:
            goals = task.sample_goals(rng, B)  # line 7: g ~ U(goal bounds), or where the agent can be
            shape_targets = None
            if n_focus:  # concurrent training: some goals at what the instructions need
                chosen = focus_goals[rng.integers(len(focus_goals), size=n_focus)]
                if config.focus_points:
                    shape_targets = chosen
                else:
                    goals[:n_focus] = chosen
            _, idx = buffer.nearest(goals, k=min(config.k, len(buffer)))  # line 8: nearest buffer goal
            pick = idx[:, 0] if idx.shape[1] == 1 else idx[np.arange(B), rng.integers(idx.shape[1], size=B)]
            if shape_targets is not None:  # the focus targets are shapes: the most alike trajectory
                pick[:n_focus] = _nearest_rows(np.concatenate(shapes), shape_targets)
            sigma = config.noise
            if n_focus and config.focus_noise is not None:  # the focused candidates' own sigma (ours)
                sigma = np.full((B, 1), config.noise)
                sigma[:n_focus] = config.focus_noise
            candidates = buffer.params[pick] + sigma * rng.standard_normal((B, P))  # line 9: + N(0, sigma^2 I)
            if config.clip:
                np.clip(candidates, config.param_low, config.param_high, out=candidates)
            if not run_round(candidates):  # lines 10-11
                return buffer
    finally:
        bar.close()


def explore(task, budget_steps: int, *, noise: float | None = None, seed: int = 0,
            config: GEPConfig | None = None, progress: bool = False, focus_goals=None) -> Buffer:
    """Fill a buffer by the Goal Exploration Process within ``budget_steps`` environment steps.

    ``noise`` is ``sigma`` of the parameter-space noise (default 0.1); when
    given it overrides ``config.noise``. ``config`` holds the other settings
    (default :class:`GEPConfig`). Every random draw comes from ``seed``: two
    calls with the same arguments return identical buffers. The budget is
    never exceeded (see the module docstring for the exact rule).
    ``progress`` shows a tqdm bar over environment steps. ``focus_goals``
    (``(m, goal_dim)``, e.g. ``task.goals(demos)``) are where a fraction
    ``config.focus_fraction`` of the sampled goals is drawn from (concurrent
    training); ignored when that fraction is 0.
    """
    config = GEPConfig() if config is None else config
    if not isinstance(config, GEPConfig):
        raise TypeError(f"config must be a GEPConfig or None, got {type(config).__name__}")
    if noise is not None:
        if not isinstance(config, GEPConfig):
            raise TypeError(f"config must be a GEPConfig or None, got {type(config).__name__}")
        config = replace(config, noise=noise)
    if focus_goals is not None:
        focus_goals = np.asarray(focus_goals, dtype=np.float64)
        dim = 2 * config.focus_points if config.focus_points else task.goal_dim
        if focus_goals.ndim != 2 or focus_goals.shape[1] != dim or len(focus_goals) == 0:
            raise ValueError(f"focus_goals must have shape (m, {dim}) with m >= 1, got {focus_goals.shape}")
        if not np.all(np.isfinite(focus_goals)):
            raise ValueError("focus_goals must be finite")
    elif config.focus_fraction > 0:
        raise ValueError("config.focus_fraction > 0 needs focus_goals (the demonstrations' goals)")
    return _run(task, budget_steps, config, seed, "gep", progress, focus_goals)


def explore_for(task, budget_steps: int, demos, *, noise: float | None = None, seed: int = 0,
                progress: bool = False) -> Buffer:
    """The method's exploration of ``task`` (:meth:`GEPConfig.for_task`): :func:`explore`, focused
    towards the demonstrations ``demos`` where the task's kind is (trajectory tasks,
    :data:`goalmap.tasks.kinds.KIND_SPECS`); on goal tasks the paper's uniform GEP, ``demos`` unused. A
    smaller budget is still exactly the head of a larger one (the focus targets are fixed by ``demos``)."""
    config = GEPConfig.for_task(task)
    return explore(task, budget_steps, noise=noise, seed=seed, config=config, progress=progress,
                   focus_goals=config.focus_of(task, demos))


def random_search(task, budget_steps: int, *, seed: int = 0, config: GEPConfig | None = None,
                  progress: bool = False) -> Buffer:
    """The baseline: controllers drawn ``~ U[param_low, param_high]`` only, with GEP's budget accounting.

    Rounds of ``config.batch_size`` fresh random controllers until the budget
    is spent (the bootstrap stage of GEP, never ending); the same budget rule
    as :func:`explore`.
    """
    return _run(task, budget_steps, GEPConfig() if config is None else config, seed, "random", progress)


def with_phase(task, phase: bool = True):
    """A copy of ``task`` whose controllers see the phase ``t / T`` as an extra input (or not).

    For the phase-input measurement of chapter 2: the copy shares everything
    with ``task`` but its ``policy`` (and so ``param_dim``).
    """
    check_bool(phase, "phase")
    new = copy.copy(task)
    new.policy = replace(task.policy, phase=phase)
    return new


# -- exploration metrics ------------------------------------------------------------------
def _position_half(goals, bounds):
    goals = np.asarray(goals, dtype=np.float64)
    if goals.ndim != 2 or goals.shape[1] < 2:
        raise ValueError(f"goals must have shape (n, d) with d >= 2, got {goals.shape}")
    low, high = as_bounds(bounds)
    if low.shape != (goals.shape[1],) or high.shape != low.shape or not np.all(low < high):
        raise ValueError(f"bounds must be (low, high) of shape ({goals.shape[1]},) with low < high")
    return goals[:, -2:], low[-2:], high[-2:]


def coverage(goals, bounds, bins: int = 20) -> float:
    """Fraction of a ``bins x bins`` grid over ``bounds`` holding at least one goal.

    ``goals`` is ``(n, goal_dim)`` and ``bounds`` the task's ``(low, high)``.
    Goals of more than two dimensions (the trajectory task's ``(o_mid, o_T)``)
    are counted by their last two, the final position ``o_T`` (ours). Goals on
    or beyond a bound count in the edge cell.
    """
    bins = _check_int(bins, "bins", 1)
    g, low, high = _position_half(goals, bounds)
    if len(g) == 0:
        return 0.0
    cell = np.clip(np.floor((g - low) / (high - low) * bins).astype(np.int64), 0, bins - 1)
    return len(np.unique(cell[:, 0] * bins + cell[:, 1])) / bins**2


def diversity(goals, k: int = 3) -> float:
    """Mean distance of each goal to its ``k`` nearest other goals, in the full goal space.

    ``nan`` for ``k`` goals or fewer.
    """
    k = _check_int(k, "k", 1)
    g = np.asarray(goals, dtype=np.float64)
    if g.ndim != 2:
        raise ValueError(f"goals must have shape (n, goal_dim), got {g.shape}")
    if len(g) <= k:
        return float("nan")
    d, _ = cKDTree(g).query(g, k=k + 1)
    return float(d[:, 1:].mean())  # column 0 is the goal itself (or an identical one: distance 0 either way)


def exploration_curve(buffer: Buffer, bounds, at_steps) -> dict:
    """Coverage and diversity of ``buffer`` as they stood after each of ``at_steps`` environment steps.

    Returns arrays ``steps``, ``entries`` (buffer size then), ``coverage`` and
    ``diversity``, one value per step count.
    """
    at = np.asarray(at_steps, dtype=np.int64).reshape(-1)
    n = np.searchsorted(buffer.step_counts, at, side="right")
    goals = buffer.goals
    return {
        "steps": at,
        "entries": n,
        "coverage": np.array([coverage(goals[:m], bounds) for m in n]),
        "diversity": np.array([diversity(goals[:m]) for m in n]),
    }


def exploration_curves(task, budget_steps: int, at_steps, *, seeds, method: str = "gep", noise: float | None = None,
                       config: GEPConfig | None = None, progress: bool = False) -> dict:
    """:func:`exploration_curve` of one run per seed (:func:`explore` or :func:`random_search`), stacked.

    Returns ``steps`` ``(K,)`` and ``coverage``, ``diversity``, ``entries``
    ``(n_seeds, K)``, plus ``seeds``. One run of ``budget_steps`` per seed
    gives every point of its curve (:meth:`Buffer.head`).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method == "random" and noise is not None:
        raise ValueError("noise applies to method='gep' only")
    seeds = tuple(seeds)
    if not seeds:
        raise ValueError("seeds must hold at least one seed")
    rows = []
    for seed in tqdm(seeds, disable=not progress, desc=f"{method} {task.name}", unit="seed"):
        if method == "gep":
            buf = explore(task, budget_steps, noise=noise, seed=seed, config=config)
        else:
            buf = random_search(task, budget_steps, seed=seed, config=config)
        rows.append(exploration_curve(buf, task.goal_bounds, at_steps))
    out = {key: np.stack([r[key] for r in rows]) for key in ("coverage", "diversity", "entries")}
    return {"steps": rows[0]["steps"], "seeds": np.asarray(seeds), **out}
