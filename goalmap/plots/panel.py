"""Follow an instruction yourself (chapter 4): choose an instruction or place a new target, follow it, watch.

:func:`follow_target` is the logic, with no widget. A choice is an **instruction** index ``k``, followed by
the whole method (CEM on ``Dist_phi(c_k, g)`` then GSP, as ``follower.follow(task)`` follows ``k``), or a
**new target** ``(x, y)``, a point of the arena no instruction names. A new target has no code, and
``Dist_phi``, learned from demonstrations of the task's instructions, knows nothing of it; but in a goal task
a goal is where the episode ends, so the target *is* the goal "reach (x, y)" asks for, and the goal-policy
half of the method follows it: GSP takes the buffer entry whose goal is nearest
(:func:`goalmap.method.gsp.nearest_policies`). It runs in the arena with the target added to the task's targets (a
task made with ``targets=``, as ``goalmap follow --targets`` makes it), so the episode ends when it touches
the target, and is scored as that task's last instruction, "reach" the new target. New targets need a goal
task and the task's own goal space; a target at one of the task's targets is that target's instruction.

:func:`draw_choices` draws followed choices into Matplotlib axes (the book's static figure);
:func:`follow_panel` is the ipywidgets panel (the ``[lab]`` extra), shown only where :func:`panel_is_live`.
"""

from __future__ import annotations

import html
import importlib.util
import io
import os
from dataclasses import dataclass

import numpy as np

from goalmap.core.checks import check_int
from goalmap.core.trajectories import Trajectories
from goalmap.envs.drawing import draw_arena, instruction_colors
from goalmap.method.follower import InstructionFollower
from goalmap.method.gsp import nearest_policies
from goalmap.plots.arenas import draw_trajectories
from goalmap.plots.exploration import goal_positions
from goalmap.tasks import Task, make_task

__all__ = ["Followed", "FollowPanel", "draw_choices", "draw_followed_target", "follow_panel", "follow_target",
           "panel_is_live"]


@dataclass
class Followed:
    """One choice followed: in ``task`` (the one given, or it with the new target added), as its ``instruction``."""

    task: Task
    instruction: int
    meaning: str
    goal: np.ndarray
    """``(goal_dim,)``: CEM's ``g*`` (or the enumerated entry's goal) for an instruction; a new target itself."""
    goal_xy: np.ndarray | None
    """The goal's final position, drawn as a cross (``None`` in a goal space of no positions)."""
    entry: int
    """The buffer entry GSP chose; ``params`` its controller, ``trajectory`` its rollout (one row)."""
    params: np.ndarray
    trajectory: Trajectories
    score: float
    success: bool
    new_target: bool


def _check(follower, task):
    if not isinstance(follower, InstructionFollower) or not follower.fitted:
        raise TypeError(f"follower must be a fitted InstructionFollower, got {follower!r}")
    if not isinstance(task, Task):
        raise TypeError(f"task must be a goalmap Task, got {type(task).__name__}")
    if isinstance(follower.info.get("task"), dict):  # codes and controllers of other sizes are refused downstream
        task.check_same(follower.info["task"], "this follower")


def _target(task, choice) -> np.ndarray:
    try:
        target = None if choice is None or isinstance(choice, (bool, str)) else np.asarray(choice, dtype=np.float64)
    except (TypeError, ValueError):
        target = None
    if target is None:
        raise TypeError(f"choice must be an instruction index (int) or a target (x, y), got {choice!r}")
    low, high = task.obs_bounds
    if target.shape != (2,) or not np.all(np.isfinite(target)):
        raise ValueError(f"choice must be a finite target (x, y), got {choice!r}")
    if np.any(target < low) or np.any(target > high):
        raise ValueError(f"choice: the target {target.tolist()} lies outside the arena [{low[0]:g}, {high[0]:g}]^2")
    return target


def follow_target(follower, task, choice, *, search: str | None = None, seed: int = 0) -> Followed:
    """Follow ``choice``, an instruction index of ``task`` or a new target ``(x, y)`` (see the module docstring)."""
    _check(follower, task)
    if isinstance(choice, (int, np.integer)) and not isinstance(choice, bool):
        k = int(choice)
        if not 0 <= k < task.n_instructions:
            raise ValueError(f"choice must be an instruction index in [0, {task.n_instructions}), got {k}")
    else:
        target = _target(task, choice)
        same = np.flatnonzero(np.linalg.norm(task.targets - target, axis=1) < 1e-9) if task.kind == "goal" else []
        if not len(same) and (task.kind != "goal" or follower.space.name != "task"):
            raise ValueError(f"choice: a new target is a goal only in a goal task's own goal space (where the "
                             f"episode ends); task {task.name!r}, goal space {follower.space.name!r}: choose one "
                             f"of its instructions (an index)")
        if not len(same):
            try:
                new = make_task(task.name, targets=np.vstack([task.targets, target]), action_space=task.action_space)
            except ValueError as exc:
                raise ValueError(f"choice: the target {target.tolist()} cannot be placed in the arena: {exc}") from exc
            params, idx = nearest_policies(follower.buffer, target[None])  # GSP, the target as the goal
            trajectory, k = new.rollout(params), new.n_instructions - 1
            score = float(new.score(trajectory, np.array([k]))[0])
            return Followed(new, k, f"new target ({target[0]:+.2f}, {target[1]:+.2f})", target, target,
                            int(idx[0]), params[0], trajectory, score, bool(new.success(score)), True)
        k = int(same[0])  # one of the task's own targets: its instruction ("reach target k"), by the whole method
    chosen = follower.select(task.instructions[k: k + 1], search=search, seed=seed)
    trajectory = task.rollout(chosen.params)
    score = float(task.score(trajectory, np.array([k]))[0])
    xy = goal_positions(chosen.goals)[0] if follower.space.name == "task" else None
    return Followed(task, k, task.meanings[k], chosen.goals[0], xy, int(chosen.index[0]), chosen.params[0],
                    trajectory, score, bool(task.success(score)), False)


def draw_followed_target(ax, followed: Followed):
    """The arena with the choice's target ringed, its goal (a cross) and its followed trajectory; returns ``ax``."""
    f = followed
    draw_arena(ax, f.task, instruction=f.instruction, labels=True)
    draw_trajectories(ax, f.trajectory, color=instruction_colors(f.task.n_instructions)[f.instruction],
                      alpha=0.95, lw=1.8)
    if f.goal_xy is not None:
        ax.plot(f.goal_xy[0], f.goal_xy[1], "x", color="black", ms=7, mew=2, zorder=8, gid="goal")
    ax.set_title(f"{f.meaning}: {f.score:.3f} {'ok' if f.success else 'miss'}")
    ax.set_xticks([])
    ax.set_yticks([])
    return ax


def draw_choices(axes, follower, task, choices, *, search: str | None = None, seed: int = 0) -> list:
    """Follow each of ``choices`` and draw it into its own axis of ``axes`` (the panel's static figure).

    Returns the :class:`Followed` of every choice.
    """
    axes, choices = np.asarray(axes, dtype=object).ravel(), list(choices)
    if not choices or len(axes) < len(choices):
        raise ValueError(f"axes must hold one axis per choice ({len(choices)} choices), got {len(axes)} axes")
    followed = [follow_target(follower, task, c, search=search, seed=seed) for c in choices]
    for ax, f in zip(axes, followed):
        draw_followed_target(ax, f)
    return followed


def panel_is_live(environ=None) -> bool:
    """Whether to show the panel: ``GOALMAP_PANEL=1`` yes, ``0`` no; unset, whether a Jupyter server started the
    kernel for a notebook (it sets ``JPY_SESSION_NAME``; the book's build, nbconvert and nbval, which run
    notebooks through nbclient, do not) and ipywidgets is installed."""
    environ = os.environ if environ is None else environ
    flag = environ.get("GOALMAP_PANEL", "")
    if flag not in ("", "0", "1"):
        raise ValueError(f"GOALMAP_PANEL must be 1 (show the panel) or 0 (do not), got {flag!r}")
    if flag or not environ.get("JPY_SESSION_NAME"):
        return flag == "1"
    return importlib.util.find_spec("ipywidgets") is not None


@dataclass
class FollowPanel:
    """The panel's widgets (it displays as ``widget``) and ``result``, the :class:`Followed` last shown."""

    widget: object
    choice: object
    x: object
    y: object
    animate: object
    button: object
    status: object
    figure: object
    animation: object
    result: Followed | None = None

    def _repr_mimebundle_(self, **kwargs):
        return self.widget._repr_mimebundle_(**kwargs)


def follow_panel(follower, task, *, choice: int = 0, animate: bool = False, size: int = 220,
                 search: str | None = None, seed: int = 0) -> FollowPanel:
    """An ipywidgets panel: an instruction or "a new target" (the x and y sliders span the arena), then Follow
    shows the followed trajectory (:func:`draw_followed_target`) and, with "animate", its animation
    (:func:`goalmap.plots.animation.follow_frames`, ``size`` pixels) as a GIF. A moved slider picks the new target."""
    try:
        import ipywidgets as w
    except ImportError as exc:
        raise ImportError("the panel needs ipywidgets: pip install -e '.[lab]' in a clone of goalmap "
                          "(or make lab)") from exc
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from goalmap.plots.animation import animation_bytes, follow_frames

    _check(follower, task)
    if check_int(choice, "choice", 0) >= task.n_instructions:
        raise ValueError(f"choice must be an instruction index in [0, {task.n_instructions}), got {choice}")
    check_int(size, "size", 32)  # pixels of the animation
    (lx, ly), (hx, hy) = task.obs_bounds
    options = [(f"{k}: {m}", k) for k, m in enumerate(task.meanings)] + [("a new target at (x, y)", -1)]
    slider = dict(step=(hx - lx) / 200, continuous_update=False, readout_format=".3f")
    p = FollowPanel(
        widget=None, choice=w.Dropdown(options=options, value=int(choice), description="follow"),
        x=w.FloatSlider(value=0.5 * (lx + hx), min=lx, max=hx, description="x", **slider),
        y=w.FloatSlider(value=0.5 * (ly + hy), min=ly, max=hy, description="y", **slider),
        animate=w.Checkbox(value=bool(animate), description="animate"),
        button=w.Button(description="Follow", button_style="primary"), status=w.HTML(),
        figure=w.Image(format="png"), animation=w.Image(format="gif", layout=w.Layout(display="none")))
    for s in (p.x, p.y):
        s.observe(lambda _: setattr(p.choice, "value", -1), names="value")

    def on_click(_=None):
        picked = p.choice.value if p.choice.value >= 0 else (p.x.value, p.y.value)
        try:
            p.result = f = follow_target(follower, task, picked, search=search, seed=seed)
        except ValueError as exc:
            p.status.value = f"<b>cannot follow it</b>: {html.escape(str(exc))}"
            return
        p.status.value = html.escape(f"{f.meaning}: goal {np.round(f.goal, 3).tolist()}, buffer entry {f.entry} "
                                     f"of {len(follower.buffer)}, score {f.score:.3f} ({'ok' if f.success else 'miss'}"
                                     f" against {f.task.success_threshold})")
        fig = Figure(figsize=(3.4, 3.4), dpi=100)
        FigureCanvasAgg(fig)
        draw_followed_target(fig.add_subplot(), f)
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png")
        p.figure.value = buf.getvalue()
        frames = follow_frames(f.task, f.params[None], instructions=[f.instruction], size=size) \
            if p.animate.value else None
        p.animation.value = b"" if frames is None else animation_bytes(frames, fps=15)
        p.animation.layout.display = None if p.animate.value else "none"

    p.button.on_click(on_click)
    p.widget = w.VBox([w.HBox([p.choice, p.animate, p.button]), w.HBox([p.x, p.y]), p.status,
                       w.HBox([p.figure, p.animation])])
    return p
