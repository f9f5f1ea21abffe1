"""The instruction follower: codes -> goals -> policies (paper sections 3.1-3.3).

:class:`InstructionFollower` puts the two modules of the paper together:

1. **Instruction-goal mapping.** A trajectory encoder ``f`` (default: the task's, ``f_goal`` for the
   goal task and ``f_traj`` for the trajectory task; :mod:`goalmap.method.encoders`) and the distance
   function ``Dist_phi(c, g)`` trained by Algorithm 1 on pairs (demonstration of ``c``, buffer
   trajectory that reached ``g``) (:mod:`goalmap.method.distance`).
2. **Goal-policy mapping.** The buffer ``Z`` of a Goal Exploration Process
   (:mod:`goalmap.method.exploration`) and the goal-searching process (:mod:`goalmap.method.gsp`): the
   cross-entropy method finds ``g* = argmin_g Dist_phi(c, g)`` (Algorithm 2, :mod:`goalmap.method.cem`) and
   the entry of ``Z`` whose goal is nearest ``g*`` gives the policy; or, by enumeration, the entry
   minimising ``Dist_phi(c, g_i)`` over ``Z``. By default (:data:`~goalmap.tasks.kinds.KIND_SPECS`)
   goal tasks search by CEM on ``g = o_T``, trajectory tasks by enumeration on the latent ``h``.

The follower learns from observation trajectories only: it reads the
demonstrations' ``obs``, ``lengths`` and ``instruction_indices``, never their
``actions``. Codes are plain vectors, so any instruction set of any size
works; the code size is fixed at :meth:`fit` and checked afterwards.

Files (:meth:`save`, :meth:`load`): :mod:`goalmap.method.saved`.
"""

from __future__ import annotations

import copy
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from goalmap.core import fit_cache
from goalmap.core.checks import check_choice, check_seed
from goalmap.core.timing import phase
from goalmap.core.trajectories import Trajectories, own_codes
from goalmap.method import gsp
from goalmap.method.buffer import Buffer
from goalmap.method.cem import CEMResult, cem
from goalmap.method.distance import DistanceFunction, fit_distance
from goalmap.method.encoders import Encoder, get_encoder
from goalmap.method.follower_config import SEARCHES, FollowerConfig
from goalmap.method.goal_index import GoalIndex
from goalmap.method.goal_spaces import GoalSpace, embed
from goalmap.method.inputs import check_buffer, check_warm_start, demo_places, demo_trajectories
from goalmap.method.saved import read_follower, write_follower
from goalmap.method.via import meeting_goals, training_goals


@dataclass
class Selection:
    """What :meth:`InstructionFollower.select` chose for each code."""

    params: np.ndarray
    """``(m, param_dim)`` the chosen controllers."""
    index: np.ndarray
    """``(m,)`` their rows in the buffer."""
    goals: np.ndarray
    """``(m, goal_dim)`` the goal searched for: CEM's ``g*``, or the chosen entry's goal (enumeration)."""
    objective: np.ndarray
    """``(m,)`` ``Dist_phi(c, goals)``."""
    cem: CEMResult | None = None
    """The CEM run (``search="cem"`` only)."""
    entry_goals: np.ndarray | None = None
    """``(m, goal_dim)`` the goal of the chosen entries that GSP matched (the nearest to ``g*``, or the one
    enumerated; on a relabelled buffer, the pair of its path that was matched)."""


class InstructionFollower:
    """Maps instruction codes to controllers of a buffer through goals (see the module docstring).

    ``follower = InstructionFollower(config).fit(task, buffer, demos)``; then
    ``follower.policy_for(codes)`` gives one controller per code and
    ``follower.evaluate(task)`` the score of every instruction of ``task``.
    """

    learns_from = "observations"  # the follower protocol (goalmap.method.protocol)
    warm_starts = True  # fit(warm_start=...)

    def __init__(self, config: FollowerConfig | None = None, *, progress: bool = False):
        config = FollowerConfig() if config is None else config
        if not isinstance(config, FollowerConfig):
            raise TypeError(f"config must be a FollowerConfig, got {type(config).__name__}")
        self.config = self.asked = config  # asked: as given; config: resolved for the task at each fit
        self.progress = bool(progress)
        self.encoder: Encoder | None = None
        self.distance: DistanceFunction | None = None
        self.buffer: Buffer | None = None
        self.space: GoalSpace | None = None
        """The buffer's goals in the configured goal space (:mod:`goalmap.method.goal_spaces`)."""
        self._index = None  # (buffer, entries, distance, GoalIndex) of the last enumeration
        self.info: dict = {}
        """What the follower was fitted on: task name, kind, sizes, bounds, seeds, number of demos."""

    # -- sizes -------------------------------------------------------------------------
    @property
    def fitted(self) -> bool:
        """Whether :meth:`fit` (or :meth:`load`) has run."""
        return self.distance is not None and self.buffer is not None

    def _need_fit(self):
        if not self.fitted:
            raise RuntimeError("this InstructionFollower is not fitted: call fit(task, buffer, demos) first")

    @property
    def code_dim(self) -> int:
        """Size of the instruction codes the follower was trained on."""
        self._need_fit()
        return self.distance.code_dim

    @property
    def goal_dim(self) -> int:
        """Size of a goal."""
        self._need_fit()
        return self.distance.goal_dim

    # -- checks ------------------------------------------------------------------------
    def _check_codes(self, codes) -> np.ndarray:
        try:
            arr = np.asarray(codes, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"codes must be a numeric array of shape (m, {self.code_dim}), got {codes!r}") from exc
        if arr.ndim == 1:
            arr = arr[None]
        if arr.ndim != 2 or arr.shape[1] != self.code_dim:
            raise ValueError(f"codes must have shape (m, {self.code_dim}): this follower was trained on "
                             f"{self.code_dim}-D instruction codes, got shape {np.shape(codes)}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("codes must be finite (no NaN or inf)")
        return arr

    # -- training ----------------------------------------------------------------------
    def fit(self, task, buffer: Buffer, demos, *, seed: int = 0,
            warm_start: "InstructionFollower | None" = None) -> "InstructionFollower":
        """Fit the encoder on the buffer's trajectories and train ``Dist_phi`` (Algorithm 1); keep ``buffer``.

        ``demos`` are demonstrations of ``task``'s instructions (at least one
        per instruction); only their observations are used. Demos with codes of their own (``demos.codes``:
        :func:`goalmap.language.label_demos`) train on those, and need not cover every instruction. ``warm_start``
        (ours, optional): a follower of the same config fitted on a *prefix*
        of ``buffer`` (a smaller budget of the same exploration, as in the
        experiments' budget grids); its encoder's and ``Dist_phi``'s weights
        start this fit's training. It has seen nothing this buffer does not
        hold, so no data of a larger budget leaks into a smaller one; a
        follower fitted on anything but a prefix is refused. Returns ``self``.
        """
        seed = check_seed(seed)
        buffer = check_buffer(task, buffer)
        self.config = self.asked.for_task(task)  # the task's kind's search and goal space where left None
        demo_tr, idx = demo_trajectories(task, demos)
        demo_codes = own_codes(demos, task.code_dim)
        if warm_start is not None:
            check_warm_start(warm_start, InstructionFollower, self.config, buffer)
        name = self.config.encoder_for(task)  # f_goal(tau) = o_T, f_traj, or the one the config names
        cls = get_encoder(name)
        init = {}
        if warm_start is not None and cls.warm_starts:
            init = {"init": warm_start.encoder}
        trajectories, enc_config = buffer.trajectories(), self.config.encoder_config(name)

        def fit():
            return cls.fit(trajectories, task.obs_bounds, config=enc_config, seed=seed, progress=self.progress, **init)

        self.encoder = fit() if init else fit_cache.encoder_fit(cls, trajectories, task.obs_bounds,
                                                                  config=enc_config, seed=seed, fit=fit)
        self.buffer = buffer
        self.space = GoalSpace.of(self.config.goal_space, task=task, buffer=buffer, encoder=self.encoder,
                                  points=self.config.goal_points, relabel=self.config.relabel,
                                  stride=self.config.relabel_stride)
        self._fit_distance(task, demo_tr, idx, seed, init=None if warm_start is None else warm_start.distance,
                           demo_codes=demo_codes)
        return self

    def _fit_distance(self, task, demo_tr, idx, seed, init=None, demo_codes=None):
        codes = np.asarray(task.instructions, dtype=np.float64)
        if self.config.via_rule == "meet":  # v from where the instructions' demonstrations meet (ours)
            demo_h = meeting_goals(demo_tr, idx, task.environment.half_width)
        else:
            demo_h = self.encoder.encode(demo_tr)  # f(tau)
        if self.config.relabel or self.config.near_demos:
            if self.encoder.latent_dim != self.space.dim:
                raise ValueError(f"relabel and near_demos need an encoder whose output is the goal space's "
                                 f"({self.space.dim}-D), got {self.encoder.name!r} ({self.encoder.latent_dim}-D)")
            goals = training_goals(self.space.goals, demo_h, self.config, task.environment.half_width, seed)
            goal_h, targets = goals, None  # the "via" space is f's own: a goal is what a path that reached it encodes to
        else:
            goals, goal_h = self.space.goals, self.encoder.encode(self.buffer.trajectories())
            # an encoder that compares trajectories its own way gives Dist_phi's targets itself
            targets = (self.encoder.pair_distances(demo_tr, self.buffer.trajectories()) if self.encoder.compares_pairs
                       else None)
        if init is not None and (init.goal_dim != self.space.dim or init.code_dim != codes.shape[1]):
            init = None  # another instruction set or goal space: nothing to start from
        self.distance = fit_distance(codes[idx] if demo_codes is None else demo_codes, demo_h, goals, goal_h,
                                     self.space.bounds, config=self.config.distance, seed=seed, progress=self.progress,
                                     init=init, targets=targets)
        self.info = {
            "task_name": task.name, "kind": task.kind, "encoder": self.encoder.name,
            "goal_space": self.space.name, "n_instructions": int(task.n_instructions),
            "code_dim": int(task.code_dim), "goal_dim": int(self.space.dim), "param_dim": int(task.param_dim),
            "goal_bounds": [np.asarray(b, dtype=np.float64).tolist() for b in self.space.bounds],
            "n_demos": int(len(idx)), "seed": int(seed), "buffer_entries": int(len(self.buffer)),
            "buffer_steps": int(self.buffer.steps), "task": task.identity(),
            **({} if demo_codes is None else {"demo_codes": "own"}),  # each demo's own code (Demos.codes)
            **demo_places(demo_tr, idx, task.n_instructions),
        }

    def fit_distance(self, task, demos, *, seed: int = 0) -> "InstructionFollower":
        """Retrain ``Dist_phi`` only, for ``task``'s (new) instruction set, keeping the encoder and buffer.

        This is how the follower adapts to an unfamiliar instruction set
        (experiment E2): new demonstrations, no new environment steps.
        """
        self._need_fit()
        seed = check_seed(seed)
        check_buffer(task, self.buffer)
        demo_tr, idx = demo_trajectories(task, demos)
        self._fit_distance(task, demo_tr, idx, seed, demo_codes=own_codes(demos, task.code_dim))
        return self

    def with_buffer(self, buffer: Buffer, task=None) -> "InstructionFollower":
        """A follower sharing this one's encoder and ``Dist_phi`` but choosing policies from ``buffer``.

        This is how the follower adapts to a new action space (experiment
        E3): re-explore, keep the instruction-goal mapping. ``task`` (the new
        action space's) checks the buffer's sizes.
        """
        self._need_fit()
        if task is not None:
            check_buffer(task, buffer)
        elif not isinstance(buffer, Buffer) or len(buffer) == 0:
            raise ValueError("buffer must be a non-empty goalmap Buffer")
        if buffer.goal_dim != self.buffer.goal_dim:
            raise ValueError(f"buffer goals are {buffer.goal_dim}-D, this follower's are {self.buffer.goal_dim}-D")
        new = copy.copy(self)
        new.buffer = buffer
        new.space = self._space_over(buffer)
        new.info = dict(self.info, buffer_entries=int(len(buffer)), buffer_steps=int(buffer.steps),
                        param_dim=int(buffer.param_dim))
        if task is not None:
            new.info["task"] = task.identity()
        else:
            new.info.pop("task", None)  # a buffer of another body: the task it follows is not known
        return new

    def _space_over(self, buffer) -> GoalSpace:
        """This follower's goal space over ``buffer``, in the box ``Dist_phi`` was trained in."""
        name, bounds = self.config.goal_space, self.distance.bounds
        if name == "task":
            return GoalSpace(name, buffer.goals, bounds, buffer)
        if self.config.relabel:
            return GoalSpace.of(name, task=None, buffer=buffer, encoder=self.encoder, relabel=True,
                                stride=self.config.relabel_stride, bounds=bounds)
        goals = embed(name, buffer.trajectories(), task=None, encoder=self.encoder, points=self.config.goal_points)
        return GoalSpace(name, goals, bounds)

    # -- following ---------------------------------------------------------------------
    def _code_seeds(self, codes: np.ndarray, seed: int) -> list:
        """One random stream per code, from ``seed`` and the code itself (ours).

        So a code's goal does not depend on the other codes it is searched with.
        """
        return [np.random.SeedSequence([seed, zlib.crc32((c + 0.0).tobytes())]) for c in codes]

    def goals_for(self, codes, *, seed: int = 0, record: bool = False) -> CEMResult:
        """CEM's ``g* = argmin_g Dist_phi(c, g)`` for each code (Algorithm 2), batched over the codes.

        Equal codes get equal goals; ``seed`` and the code seed each code's samples.
        """
        self._need_fit()
        codes = self._check_codes(codes)
        seed = check_seed(seed)
        unique, inverse = np.unique(codes, axis=0, return_inverse=True)
        inverse = np.ravel(inverse)
        res = cem(self.distance.objective(unique), len(unique), self.distance.bounds, config=self.config.cem,
                  seed=self._code_seeds(unique, seed), record=record, progress=self.progress)
        if len(unique) == len(codes) and np.array_equal(inverse, np.arange(len(codes))):
            return res
        history = None if res.history is None else {k: [v[inverse] for v in vs] for k, vs in res.history.items()}
        return CEMResult(res.goals[inverse], res.objective[inverse], res.mu[inverse], res.sigma[inverse],
                         res.iterations, res.stop_reason, history, res.problem_iterations[inverse])

    @phase("search")
    def select(self, codes, *, search: str | None = None, seed: int = 0, record: bool = False) -> Selection:
        """Choose one buffer entry per code, by CEM then the nearest goal, or by enumeration."""
        self._need_fit()
        search = check_choice(self.config.search if search is None else search, "search", SEARCHES)
        codes = self._check_codes(codes)
        if search == "cem":
            res = self.goals_for(codes, seed=seed, record=record)
            rows = self.space.nearest_rows(res.goals)  # GSP: the entry whose goal is nearest g*
            idx = self.space.entry_of(rows)
            return Selection(self.buffer.params[idx].copy(), idx, res.goals, res.objective, res,
                             np.asarray(self.space.goals[rows], dtype=np.float64))
        # GSP by enumeration: argmin_i Dist_phi(c, g_i) over the buffer's goals
        unique, inverse = np.unique(codes, axis=0, return_inverse=True)  # equal codes, equal answers
        inverse = np.ravel(inverse)
        if self.config.enumerate_index:
            idx, best = self.goal_index().argmin(unique)
        elif self.space.name == "task":
            _, idx, best = gsp.enumerate_policies(self.buffer, lambda goals: self.distance.pairwise(unique, goals),
                                                  chunk_size=self.config.enumerate_chunk, return_scores=True)
        else:
            scores = self.distance.pairwise(unique, self.space.goals)
            idx = np.argmin(scores, axis=1)
            best = scores[np.arange(len(unique)), idx]
        rows, best = idx[inverse], best[inverse]
        idx = self.space.entry_of(rows)
        chosen = np.asarray(self.space.goals[rows], dtype=np.float64)
        return Selection(self.buffer.params[idx].copy(), idx, chosen, best, None, chosen.copy())

    def goal_index(self) -> GoalIndex:
        """The branch-and-bound index of the buffer's goals for ``Dist_phi`` (built on first use, then kept)."""
        self._need_fit()
        cached = self._index
        if cached is None or cached[0] is not self.buffer or cached[1] != len(self.buffer) \
                or cached[2] is not self.distance:
            self._index = cached = (self.buffer, len(self.buffer), self.distance,
                                    GoalIndex(self.distance, self.space.goals))
        return cached[3]

    def policy_for(self, codes, *, search: str | None = None, seed: int = 0) -> np.ndarray:
        """``(m, param_dim)``: one controller of the buffer per code (``codes`` ``(m, code_dim)``).

        ``search`` overrides the configured goal search (``"cem"`` or
        ``"enumerate"``); ``seed`` seeds CEM's samples.
        """
        return self.select(codes, search=search, seed=seed).params

    @phase("evaluation")
    def follow(self, task, *, search: str | None = None, seed: int = 0) -> tuple[np.ndarray, Trajectories]:
        """Follow every instruction of ``task``: ``(scores (n_instructions,), trajectories)``."""
        self._need_fit()
        if task.code_dim != self.code_dim:
            raise ValueError(f"task {task.name!r} has {task.code_dim}-D instruction codes, this follower was "
                             f"trained on {self.code_dim}-D codes")
        if task.param_dim != self.buffer.param_dim:
            raise ValueError(f"task {task.name!r} controllers have {task.param_dim} parameters, the buffer's "
                             f"have {self.buffer.param_dim}")
        if isinstance(self.info.get("task"), dict):
            task.check_same(self.info["task"], "this follower")  # the same layout, body and instructions
        params = self.policy_for(task.instructions, search=search, seed=seed)
        trajectories = task.rollout(params)
        return task.score(trajectories, np.arange(task.n_instructions)), trajectories

    def follow_codes(self, task, codes, instruction_indices=None, *, search: str | None = None, seed: int = 0):
        """Roll out the controller of each code ``(m, code_dim)`` in ``task``: ``(scores or None, trajectories)``;
        ``instruction_indices`` ``(m,)`` (what each code means) scores them by ``task``'s metric."""
        trajectories = task.rollout(self.policy_for(codes, search=search, seed=seed))
        return None if instruction_indices is None else task.score(trajectories, instruction_indices), trajectories

    def follow_sentences(self, task, sentences, instruction_indices=None, **kwargs):
        """:meth:`follow_codes` (same ``search`` and ``seed``) for English ``sentences``, by ``task``'s encoder."""
        return self.follow_codes(task, task.encode_sentences(sentences), instruction_indices, **kwargs)

    def evaluate(self, task, *, search: str | None = None, seed: int = 0) -> np.ndarray:
        """The score of every instruction of ``task`` (``(n_instructions,)``, lower is better)."""
        return self.follow(task, search=search, seed=seed)[0]

    # -- files (goalmap.method.saved) ----------------------------------------------------
    def save(self, path) -> Path:
        """Write the follower to the directory ``path``; returns it (:func:`goalmap.method.saved.write_follower`:
        atomic, a failure leaves the previous save as it was; a folder of other files is refused)."""
        self._need_fit()
        return write_follower(path, buffer=self.buffer, distance=self.distance, encoder=self.encoder,
                              config=self.config, info=self.info)

    @classmethod
    def load(cls, path, task=None, *, progress: bool = False, allow_version_1: bool = False) -> "InstructionFollower":
        """Read a follower written by :meth:`save` (:func:`goalmap.method.saved.read_follower`).

        ``FileNotFoundError`` for a missing directory or file, ``ValueError``
        for a truncated, corrupted or mismatched one: a file whose sha256 is
        not the one recorded, or weights that are not finite. With ``task``,
        also ``ValueError`` unless it is the task the follower was fitted on
        (its name, layout, physics and instructions). A version-1 save (no digests) only with
        ``allow_version_1``.
        """
        parts = read_follower(path, allow_version_1=allow_version_1)
        follower = cls(parts.config, progress=progress)
        follower.info, follower.distance, follower.encoder = parts.info, parts.distance, parts.encoder
        follower.buffer = parts.buffer
        follower.space = follower._space_over(follower.buffer)
        info = follower.info
        if (follower.space.dim != follower.distance.goal_dim
                or follower.buffer.param_dim != info.get("param_dim")
                or len(follower.buffer) != info.get("buffer_entries")):
            raise ValueError(f"{path}: buffer.npz does not match follower.json (goal_dim, param_dim or entries)")
        if task is not None:
            if task.name != info.get("task_name"):
                raise ValueError(f"{path} holds a follower of {info.get('task_name')!r}, not of {task.name!r}")
            task.check_same(info.get("task") or {}, f"the follower in {path}")
        return follower

    def __repr__(self) -> str:
        if not self.fitted:  # search None: the task's kind's, chosen at the fit
            return f"InstructionFollower(search={self.config.search!r}, not fitted)"
        return (f"InstructionFollower({self.info.get('task_name')!r}, codes={self.code_dim}-D, "
                f"goals={self.goal_dim}-D, buffer={len(self.buffer)} entries, search={self.config.search!r})")

