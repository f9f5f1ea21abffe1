"""The settings of an :class:`~goalmap.method.follower.InstructionFollower`, in one frozen dataclass."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace

from goalmap.core.checks import check_bool, check_choice, check_instance, check_positive_int
from goalmap.method.cem import CEMConfig
from goalmap.method.distance import DistanceConfig
from goalmap.method.encoders import get_encoder
from goalmap.method.goal_spaces import goal_space_names
from goalmap.tasks.kinds import kind_spec

SEARCHES = ("cem", "enumerate")

#: The method's goal space and search per kind of task, where a config leaves them ``None``. Goal
#: tasks: the task's goal ``o_T``, searched by CEM (the paper's Algorithm 2). Trajectory tasks: the
#: encoder's latent ``h`` searched by enumeration, the pick of experiment T1 by its rule written before
#: its runs (:func:`goalmap.experiments.catalog.trajectory_goals.pick_default`).
__all__ = ["SEARCHES", "FollowerConfig"]


@dataclass(frozen=True)
class FollowerConfig:
    """Everything the follower's training and search depend on (ours unless said otherwise)."""

    search: str | None = None
    """Goal search: ``"cem"`` (Algorithm 2, then the nearest buffer goal) or ``"enumerate"`` (over the
    buffer); ``None``: the task's kind's (:data:`goalmap.tasks.kinds.KIND_SPECS`)."""
    encoder: str | None = None
    """The trajectory encoder ``f`` by its registered name (:func:`goalmap.method.encoders.get_encoder`);
    ``None``: the task's default (``task.encoder``: ``f_goal`` or ``f_traj``)."""
    encoders: dict = field(default_factory=dict)
    """Settings per encoder name: a dict of fields of that encoder's ``Config`` (or a ``Config``),
    overriding its defaults, e.g. ``{"gru-autoencoder": {"epochs": 15}}``."""
    goal_space: str | None = None
    """What ``Dist_phi`` takes as a goal (:mod:`goalmap.method.goal_spaces`): ``"task"`` (the task's feature,
    ``o_T`` or ``(o_mid, o_T)``; ours), ``"latent"`` (the encoder's latent ``h``; the paper's reading)
    or ``"points"`` (``goal_points`` points of the trajectory; ours, a control); ``None``: the task's
    kind's (:data:`goalmap.tasks.kinds.KIND_SPECS`)."""
    goal_points: int = 8
    """Points per trajectory of the ``"points"`` goal space."""
    relabel: bool = False
    """Hindsight relabelling of the buffer (ours; ``"via"`` goal space only): every pair ``(o_t, o_t')``,
    ``t <= t'``, of each stored path counts as a goal its entry reached (:func:`goalmap.method.via.relabel`)."""
    relabel_stride: int = 1
    """Steps between the relabelled points of a path (1: every step)."""
    near_demos: float = 0.0
    """Fraction of ``Dist_phi``'s training goals drawn near the demonstrations' goals (ours; ``"via"`` only):
    Gaussian around a demonstration's goal, the rest from the buffer's goals, so that ``Dist_phi`` is accurate
    where its minimum lies."""
    near_sigma: float = 0.05
    """Standard deviation of those draws, as a fraction of the arena's half-width."""
    via_rule: str = "two-leg"
    """How a demonstration's intermediate point ``v`` is read (``"via"`` goal space; both ours):
    ``"two-leg"`` from its own path (:func:`goalmap.method.via.intermediate_points`), ``"meet"`` from where
    the demonstrations of the instructions that share its first leg meet (:func:`goalmap.method.via.meeting_points`)."""
    distance_goals: int = 20_000
    """``Dist_phi``'s training goals when the buffer is relabelled or goals are drawn near the demonstrations
    (a seeded sample of the relabelled goals, plus the draws)."""
    distance: DistanceConfig = field(default_factory=DistanceConfig)
    """``Dist_phi``'s architecture and training (Algorithm 1)."""
    cem: CEMConfig = field(default_factory=CEMConfig)
    """The cross-entropy method's settings (Algorithm 2)."""
    enumerate_index: bool = True
    """Enumerate with :class:`goalmap.method.goal_index.GoalIndex` (exact branch and bound, ours); ``False``
    scores every buffer goal through :func:`goalmap.method.gsp.enumerate_policies`. Both return the same entries."""
    enumerate_chunk: int = 8192
    """Buffer goals scored per call when every goal is scored (bounds memory on a large buffer)."""

    def __post_init__(self):
        if self.search is not None:
            check_choice(self.search, "search", SEARCHES)
        for name, cls in (("distance", DistanceConfig), ("cem", CEMConfig)):
            check_instance(getattr(self, name), name, cls)
        if self.encoder is not None and not isinstance(self.encoder, str):
            raise TypeError(f"encoder must be an encoder's name or None, got {self.encoder!r}")
        check_instance(self.encoders, "encoders", dict, "dict of encoder name -> settings")
        settings = {}
        for name, value in self.encoders.items():
            if is_dataclass(value):
                value = asdict(value)
            if not isinstance(name, str) or not isinstance(value, dict):
                raise TypeError(f"encoders must map encoder names to dicts of settings, got {name!r}: {value!r}")
            settings[name] = {k: list(v) if isinstance(v, tuple) else v for k, v in value.items()}
        object.__setattr__(self, "encoders", settings)
        if self.goal_space is not None:
            check_choice(self.goal_space, "goal_space", goal_space_names())
        check_positive_int(self.goal_points, "goal_points")
        check_bool(self.relabel, "relabel")
        check_positive_int(self.relabel_stride, "relabel_stride")
        check_positive_int(self.distance_goals, "distance_goals")
        check_choice(self.via_rule, "via_rule", VIA_RULES)
        if self.via_rule != "two-leg" and self.goal_space not in (None, "via"):
            raise ValueError(f"via_rule needs goal_space='via', got goal_space={self.goal_space!r}")
        for name in ("near_demos", "near_sigma"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not value >= 0:
                raise ValueError(f"{name} must be a non-negative number, got {value!r}")
        if not self.near_demos < 1:
            raise ValueError(f"near_demos must lie in [0, 1), got {self.near_demos!r}")
        if (self.relabel or self.near_demos) and self.goal_space not in (None, "via"):
            raise ValueError(f"relabel and near_demos need goal_space='via', got goal_space={self.goal_space!r}")
        check_bool(self.enumerate_index, "enumerate_index")
        check_positive_int(self.enumerate_chunk, "enumerate_chunk")

    def to_dict(self) -> dict:
        """The settings as a JSON-ready nested dict. Fields added after results were committed
        (:data:`LATER_FIELDS`) appear only where they differ from their defaults, so that a run's settings,
        and its id, stay what they were."""
        d = asdict(self)
        for name in LATER_FIELDS:
            if d[name] == _DEFAULTS[name]:
                del d[name]
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "FollowerConfig":
        """The inverse of :meth:`to_dict` (also reads version-1 files' ``autoencoder`` settings)."""
        d = dict(d)
        if "autoencoder" in d:  # version 1
            d["encoders"] = {"gru-autoencoder": d.pop("autoencoder")}
        return cls(distance=DistanceConfig(**d.pop("distance")), cem=CEMConfig(**d.pop("cem")), **d)

    def for_task(self, task) -> "FollowerConfig":
        """These settings with the search and goal space left ``None`` set to ``task``'s kind's
        (:data:`goalmap.tasks.kinds.KIND_SPECS`); the follower resolves its config so when it is fitted."""
        kind = kind_spec(task.kind)
        return replace(self, search=self.search or kind.search, goal_space=self.goal_space or kind.goal_space)

    def resolved(self, task) -> dict:
        """:meth:`to_dict` of :meth:`for_task`, with the encoder ``task`` gets and its complete settings
        (what a run depends on)."""
        name = self.encoder_for(task)
        cfg = self.encoder_config(name)
        return {**self.for_task(task).to_dict(), "encoder": name,
                "encoder_config": None if cfg is None else asdict(cfg)}

    def encoder_for(self, task) -> str:
        """The encoder's name for ``task``: :attr:`encoder`, or the ``"via"`` goal space's own (``"via-point"``:
        ``Dist_phi`` then regresses Eq. (2) in that space), or the task's default."""
        if self.encoder is not None:
            return self.encoder
        if self.for_task(task).goal_space == "via":
            return "via-point"
        return task.encoder

    def encoder_config(self, name: str):
        """The settings of encoder ``name``: its ``Config`` with :attr:`encoders` ``[name]`` applied."""
        cls = get_encoder(name)
        overrides = self.encoders.get(name, {})
        if cls.Config is None:
            if overrides:
                raise ValueError(f"encoder {name!r} has no settings, got {overrides!r}")
            return None
        try:
            return cls.Config(**overrides)
        except TypeError as exc:
            raise ValueError(f"encoders[{name!r}] holds settings {cls.Config.__name__} does not have: {exc}") from exc


#: Fields of :class:`FollowerConfig` added after results were committed (the 4-D goal space's): recorded only
#: when set (:meth:`FollowerConfig.to_dict`).
#: How a demonstration's intermediate point is read (:attr:`FollowerConfig.via_rule`).
VIA_RULES = ("two-leg", "meet")

LATER_FIELDS = ("relabel", "relabel_stride", "near_demos", "near_sigma", "via_rule", "distance_goals")
_DEFAULTS = {f.name: f.default for f in fields(FollowerConfig) if f.name in LATER_FIELDS}
