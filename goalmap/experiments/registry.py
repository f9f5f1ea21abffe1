"""An experiment is one record (:class:`Experiment`), found by name in one registry.

The record holds everything the rest of goalmap needs to know about an
experiment: its title and the paper figure it reproduces, its x axis and the
unit of each method's steps, its config on every profile, its methods, the
function that runs one (task, method, seed), and the chapter of the book
that shows it. The sweep runner, the figures, the reproduction report, the
book's chapters and the book check read it; adding an experiment is writing
one record (and its runner) and calling :func:`register_experiment`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, is_dataclass
from typing import Callable

from goalmap.core.plugins import note_registration

PROFILE_NAMES = ("quick", "full")
DEFAULT_UNIT = "environment steps"


@dataclass(frozen=True)
class Experiment:
    """One experiment (see the module docstring)."""

    name: str
    """Its name on the command line and in ``results/<name>/``, e.g. ``data-efficiency``."""
    label: str
    """Short label, e.g. ``E1``."""
    title: str
    """What it measures, e.g. ``Data efficiency``."""
    paper: str
    """What of the paper it reproduces, e.g. ``paper Fig. 2``."""
    x_label: str
    """Label of its figures' x axis."""
    configs: dict
    """Its config (a frozen dataclass, JSON-able fields) per profile name, ``quick`` and ``full``."""
    methods: tuple
    """The methods it compares (``ours``, ``ppo``, ``bc``, or variants such as ``ours-sigma0.5``)."""
    runner: Callable
    """``runner(task_name, method, seed, profile, config) -> curve``: one run, a list of points
    ``{"steps", "score", "success", "scores", ...}``. A module-level function (runs go to processes)."""
    chapter: str
    """Its chapter of the book, without suffix, e.g. ``notebooks/06_data_efficiency``."""
    units: dict = None
    """The unit of each method's steps where it is not environment steps, e.g. ``{"bc": "demonstration steps"}``."""
    tasks: tuple | None = None
    """The tasks it runs on (``None``: every registered task)."""
    in_report: bool = True
    """Whether the reproduction report tables it (the paper's experiments do; ours beyond it need not)."""
    settings: Callable | None = None
    """``settings(task_name, method, profile) -> dict``: every setting a run depends on besides the
    config (the task's layout, the method's hyperparameters), recorded and hashed into its run id."""
    seeds: dict | None = None
    """Its seeds per profile name where they are not the profile's (a tuning sweep runs fewer)."""
    selection_seeds: dict | None = None
    """Seeds per profile name it also runs on to choose among its methods, never reported (the selection
    seeds, 5 to 9): their files are planned runs, not strays (:func:`goalmap.report.report.skipped_files`)."""
    profile_tasks: dict | None = None
    """The tasks it runs on by default per profile name, where they are fewer than :attr:`tasks` (a quick
    profile may leave some out; any of :attr:`tasks` can still be asked for)."""

    def __post_init__(self):
        if not self.name or not isinstance(self.name, str):
            raise ValueError(f"an experiment needs a name, got {self.name!r}")
        missing = set(PROFILE_NAMES) - set(self.configs)
        if missing:
            raise ValueError(f"experiment {self.name!r} needs a config for the profiles {sorted(missing)}")
        for profile, cfg in self.configs.items():
            if not is_dataclass(cfg):
                raise TypeError(f"configs[{profile!r}] of {self.name!r} must be a dataclass instance, got "
                                f"{type(cfg).__name__}")
        if not self.methods:
            raise ValueError(f"experiment {self.name!r} needs at least one method")
        if not callable(self.runner):
            raise TypeError(f"runner of {self.name!r} must be callable")
        object.__setattr__(self, "units", dict(self.units or {}))

    @property
    def heading(self) -> str:
        """``Data efficiency (E1, paper Fig. 2)``: the title of its figures."""
        return f"{self.title} ({self.label}, {self.paper})"

    def config(self, profile: str):
        """Its config on ``profile``."""
        if profile not in self.configs:
            raise ValueError(f"profile must be one of {tuple(self.configs)}, got {profile!r}")
        return self.configs[profile]

    def config_for(self, profile: str, task_name: str):
        """Its config on ``profile`` for ``task_name``: :meth:`config` with every step budget (a field marked
        ``metadata={"steps": True}``) multiplied by the arena's :attr:`~goalmap.envs.Environment.budget_scale`."""
        from dataclasses import fields, replace

        from goalmap.envs import get_environment, split_task_name

        cfg = self.config(profile)
        scale = get_environment(split_task_name(task_name)[0]).budget_scale
        if scale == 1:
            return cfg
        scaled = {}
        for f in fields(cfg):
            if f.metadata.get("steps"):
                v = getattr(cfg, f.name)
                scaled[f.name] = tuple(int(x) * scale for x in v) if isinstance(v, (tuple, list)) else int(v) * scale
        return replace(cfg, **scaled)

    def unit(self, method: str) -> str:
        """The unit of ``method``'s steps (default: environment steps)."""
        return self.units.get(method, DEFAULT_UNIT)

    def task_names(self, profile: str | None = None) -> tuple:
        """The tasks it runs on (on ``profile``, by default: :attr:`profile_tasks`)."""
        if profile is not None and profile in (self.profile_tasks or {}):
            return tuple(self.profile_tasks[profile])
        if self.tasks is not None:
            return tuple(self.tasks)
        from goalmap.envs import task_names

        return task_names()


_REGISTRY: dict[str, Experiment] = {}


def register_experiment(experiment: Experiment, *, replace: bool = False) -> Experiment:
    """Add ``experiment`` to the registry; returns it."""
    if not isinstance(experiment, Experiment):
        raise TypeError(f"experiment must be a goalmap.experiments.Experiment, got {type(experiment).__name__}")
    if experiment.name in _REGISTRY and not replace and _REGISTRY[experiment.name] is not experiment:
        raise ValueError(f"an experiment named {experiment.name!r} is already registered")
    _REGISTRY[experiment.name] = experiment
    note_registration()  # the module that registered it: a sweep's workers import it
    return experiment


def unregister_experiment(name: str) -> Experiment:
    """Remove the experiment ``name`` from the registry; returns its record."""
    get_experiment(name)
    return _REGISTRY.pop(name)


def get_experiment(name: str) -> Experiment:
    """The registered experiment ``name``."""
    if name not in _REGISTRY:
        raise ValueError(f"experiment must be one of {tuple(_REGISTRY)}, got {name!r}")
    return _REGISTRY[name]


def experiment_names(*, report: bool = False) -> tuple:
    """The names of the registered experiments, in registration order (``report``: those it tables)."""
    return tuple(n for n, e in _REGISTRY.items() if e.in_report or not report)


def config_dict(cfg) -> dict:
    """A config dataclass as a JSON-able dict (tuples as lists)."""
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(cfg).items()}


def config_from_dict(cls, d: dict):
    """The inverse of :func:`config_dict` for the dataclass ``cls`` (lists back to tuples)."""
    return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()})
