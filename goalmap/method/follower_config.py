"""The settings of an :class:`~goalmap.method.follower.InstructionFollower`, in one frozen dataclass."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, is_dataclass, replace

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
        check_bool(self.enumerate_index, "enumerate_index")
        check_positive_int(self.enumerate_chunk, "enumerate_chunk")

    def to_dict(self) -> dict:
        """The settings as a JSON-ready nested dict."""
        return asdict(self)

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
        """The encoder's name for ``task``: :attr:`encoder`, or the task's default."""
        return self.encoder if self.encoder is not None else task.encoder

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
