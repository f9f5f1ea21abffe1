"""The language chapter's figures (chapter 10): sentence embeddings in 2-D, ``Dist_phi`` for a sentence, typed
sentences followed, and the split table.

Import it by its module path (``from goalmap.plots import language as lplots``); nothing of it is re-exported
by :mod:`goalmap.plots`.
"""

from __future__ import annotations

import numpy as np

from goalmap.envs.drawing import draw_arena, instruction_colors
from goalmap.plots.arenas import draw_trajectories
from goalmap.plots.follower import draw_heatmap, goal_grid
from goalmap.plots.style import BOOK_TEXT_PT

__all__ = ["LABELS", "SPLIT_MARKERS", "draw_distance_map", "draw_embedding", "draw_said", "draw_split_bars",
           "figure_distance_maps", "figure_embeddings", "figure_refusal_roc", "figure_said", "figure_splits", "label",
           "pca_2d",
           "split_markdown"]

#: One marker per split of sentences (:data:`goalmap.language.SPLITS`).
SPLIT_MARKERS = {"train": "o", "paraphrase": "^", "new-words": "s", "composition": "*"}
#: Experiment L1's methods, as the chapter names them, and their colours (ours in blues, BC in greens).
LABELS = {"ours-onehot": "ours, one-hot", "ours-english": "ours, English", "ours-english-raw": "ours, raw embeddings",
          "ours-english-grounded": "ours, English, relations grounded", "bc-onehot": "BC, one-hot", "bc-english": "BC, English"}
COLORS = {"ours-onehot": "#9ecae1", "ours-english": "#1f77b4", "ours-english-raw": "#08306b",
          "ours-english-grounded": "#6baed6", "bc-onehot": "#a1d99b", "bc-english": "#2ca02c"}


def label(method: str) -> str:
    """The chapter's name of an L1 method (:data:`LABELS`), or the method itself."""
    return LABELS.get(method, method)


def pca_2d(reference, *others) -> list[np.ndarray]:
    """``reference`` ``(n, d)`` and each of ``others`` on the two leading principal axes of ``reference``.

    The axes are fitted on ``reference`` only (the training sentences); each
    axis's sign is fixed (its largest weight positive). Returns the 2-D points,
    ``reference``'s first.
    """
    ref = np.asarray(reference, dtype=np.float64)
    if ref.ndim != 2 or len(ref) < 2:
        raise ValueError(f"reference must be an (n, d) array with n >= 2, got shape {ref.shape}")
    mean = ref.mean(axis=0)
    _, _, vt = np.linalg.svd(ref - mean, full_matrices=False)
    axes = vt[:2].T
    if axes.shape[1] < 2:
        axes = np.pad(axes, ((0, 0), (0, 2 - axes.shape[1])))
    axes *= np.where(axes[np.argmax(np.abs(axes), axis=0), [0, 1]] < 0, -1.0, 1.0)
    out = []
    for x in (ref, *others):
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != ref.shape[1]:
            raise ValueError(f"every array must have shape (m, {ref.shape[1]}), got {x.shape}")
        out.append((x - mean) @ axes)
    return out


def draw_embedding(ax, points: dict, labels: dict, n_instructions: int, *, title: str | None = None):
    """Sentences in 2-D: ``points[split]`` ``(m, 2)``, coloured by ``labels[split]`` (instruction indices), one
    marker per split (:data:`SPLIT_MARKERS`; training sentences small and light, held-out ones larger).
    Returns the scatter artists by split."""
    palette = np.array(instruction_colors(n_instructions))
    out = {}
    for split, xy in points.items():
        xy, idx = np.asarray(xy, dtype=np.float64), np.asarray(labels[split])
        if xy.shape != (len(idx), 2):
            raise ValueError(f"points[{split!r}] must be ({len(idx)}, 2), got {xy.shape}")
        train = split == "train"
        out[split] = ax.scatter(xy[:, 0], xy[:, 1], c=palette[idx], marker=SPLIT_MARKERS.get(split, "x"),
                                s=14 if train else 30, alpha=0.45 if train else 0.9,
                                edgecolors="none" if train else "k", linewidths=0.4, label=split, zorder=3)
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title)
    return out


def draw_distance_map(ax, follower, task, code, *, instruction=None, resolution: int = 61, vmax=None):
    """``Dist_phi(code, g)`` over a goal task's arena (a heat map, darker is nearer), with CEM's ``g*`` as a
    cross; ``instruction`` (what the sentence was meant as) is ringed. Returns the mesh."""
    if task.goal_dim != 2:
        raise ValueError(f"a distance map needs a goal task (2-D goals), got {task.name!r}")
    code = np.asarray(code, dtype=np.float64).reshape(1, -1)
    xs, ys, goals = goal_grid(task, resolution)
    values = follower.distance.pairwise(code, goals)[0]
    mesh = draw_heatmap(ax, task, values, xs, ys, instruction=instruction, vmin=0, vmax=vmax)
    g = follower.goals_for(code).goals[0]
    ax.plot([g[0]], [g[1]], "x", color="white", ms=9, mew=2.5, zorder=7)
    ax.plot([g[0]], [g[1]], "x", color="black", ms=7, mew=1.2, zorder=8, gid="g-star")
    return mesh


def draw_said(ax, task, said, *, title: str | None = None):
    """A typed sentence followed (a :class:`goalmap.method.say.Said`): the arena (its meant instruction ringed),
    the followed trajectory in the colour of the instruction it was read as, and the goal searched for; a
    refused sentence leaves the arena empty but for the word "refused"."""
    draw_arena(ax, task, instruction=said.meant, labels=True, route=False)
    if said.refused is not None:
        ax.text(0.5, 0.5, "refused: the robot\ndoes not move", transform=ax.transAxes, ha="center", va="center",
                fontsize=BOOK_TEXT_PT, color="#b2182b", bbox={"facecolor": "white", "alpha": 0.85, "edgecolor": "#b2182b"})
        if title is not None:
            ax.set_title(title)
        return ax
    color = instruction_colors(task.n_instructions)[said.read_as]
    draw_trajectories(ax, said.trajectory, color=color, alpha=0.95, lw=2.0)
    g = np.asarray(said.goal, dtype=np.float64)
    ax.plot([g[-2]], [g[-1]], "x", color="black", ms=7, mew=1.5, zorder=8)
    if title is not None:
        ax.set_title(title)
    return ax


def _cell(mean, ci, fmt) -> str:
    if mean is None:
        return ""
    text = format(mean, fmt)
    return text if ci is None else f"{text} [{format(ci[0], fmt)}, {format(ci[1], fmt)}]"


def split_markdown(rows, label=str) -> str:
    """Rows of :func:`goalmap.experiments.catalog.language_results.split_table` as Markdown, one table per task under its
    name (narrow enough for a column): per method and split, the success rate and mean score with their
    95% intervals, and how often a sentence's code lies nearest its instruction's."""
    from goalmap.core.tables import markdown_table

    out = []
    for task in dict.fromkeys(r["task"] for r in rows):
        body = [[label(r["method"]), r["split"], f"{r['steps']:,}", r["n"],
                 _cell(r["success"], r["success_ci"], ".0%"), _cell(r["score"], r["score_ci"], ".3f"),
                 "" if r["accuracy"] is None else f"{r['accuracy']:.0%}"] for r in rows if r["task"] == task]
        out.append(f"**{task}**\n\n" + markdown_table(["method", "sentences", "steps", "seeds", "success [95% interval]",
                                                        "mean score [95% interval]", "read right"], body))
    return "\n\n".join(out)


def draw_split_bars(ax, rows, task: str, *, splits=("train", "paraphrase", "new-words", "composition"),
                    methods=("ours-english", "ours-english-raw", "bc-english")):
    """Success per split on ``task`` (rows of :func:`goalmap.experiments.catalog.language_results.split_table`): one group of
    bars per split, one bar per method with its 95% interval; the one-hot methods as horizontal lines."""
    mine = [r for r in rows if r["task"] == task]
    shown = [s for s in splits if any(r["split"] == s for r in mine)]
    width = 0.8 / len(methods)
    for m, method in enumerate(methods):
        for i, split in enumerate(shown):
            r = next((r for r in mine if r["method"] == method and r["split"] == split), None)
            if r is None:
                continue
            x = i - 0.4 + width * (m + 0.5)
            err = None if r["success_ci"] is None else [[r["success"] - max(r["success_ci"][0], 0)],
                                                        [min(r["success_ci"][1], 1) - r["success"]]]
            ax.bar(x, r["success"], width * 0.9, color=COLORS.get(method), yerr=err, capsize=2,
                   label=label(method) if i == 0 else None, zorder=3)
    for method in ("ours-onehot", "bc-onehot"):
        r = next((r for r in mine if r["method"] == method), None)
        if r is not None:
            ax.axhline(r["success"], color=COLORS[method], ls="--", lw=1.5, label=label(method), zorder=2)
    ax.set_xticks(range(len(shown)))
    ax.set_xticklabels(shown)
    ax.set_ylim(0, 1.05)
    ax.set_title(task)
    return ax


# -- the chapter's figures, whole --------------------------------------------------------------
def _instruction_handles(task):
    from matplotlib.lines import Line2D

    from goalmap.language import color_names

    names = color_names(len(task.targets))
    palette = instruction_colors(task.n_instructions)
    return [Line2D([], [], ls="", marker="o", color=palette[k], label=f"T{task.instruction_targets[k]} "
                   f"({names[task.instruction_targets[k]]})") for k in range(task.n_instructions)]


def figure_embeddings(task, splits=("train", "paraphrase", "new-words"), *, save_to=None):
    """Two panels: ``task``'s sentences by their raw embedding, then by their projected one (the instruction
    projection's linear part), each on the two leading principal axes of its training sentences; colour: the
    instruction, marker: the split."""
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    from goalmap.plots.experiments import legend_below, panel_grid
    from goalmap.plots.style import save_figure

    language = task.language
    if language is None or language.projection is None:
        raise ValueError("task must have English instructions with the instruction projection")
    pairs = {s: language.split(s) for s in splits if s in language.splits}
    raw = {s: language.embed([t for t, _ in p]) for s, p in pairs.items()}
    labels = {s: np.array([k for _, k in p]) for s, p in pairs.items()}
    projected = {s: language.projection.project(e) for s, e in raw.items()}
    fig = Figure(layout="constrained")
    axes = panel_grid(fig, 2, cols=2, row_height=3.1, extra_height=0.4)
    name = {"minilm": "MiniLM", "wordllama": "WordLlama"}.get(language.encoder.name, language.encoder.name)
    for ax, emb, title in ((axes[0], raw, f"raw {name} embedding"),
                           (axes[1], projected, "projected (LDA)")):
        points = pca_2d(emb["train"], *[emb[s] for s in pairs if s != "train"])
        draw_embedding(ax, dict(zip(["train", *[s for s in pairs if s != "train"]], points)), labels,
                       task.n_instructions, title=title)
    markers = [Line2D([], [], ls="", marker=SPLIT_MARKERS[s], color="0.4", label=s) for s in pairs]
    handles = _instruction_handles(task) + markers
    legend_below(fig, handles, [h.get_label() for h in handles], max_cols=4)
    return save_figure(fig, save_to)


def figure_distance_maps(panels, task, *, save_to=None):
    """``Dist_phi(c, g)`` of one sentence for each ``(title, follower, code, meant)`` of ``panels``, side by
    side over ``task``'s arena, on one colour scale (darker is nearer), CEM's ``g*`` a cross."""
    from matplotlib.figure import Figure

    from goalmap.plots.experiments import panel_grid
    from goalmap.plots.style import save_figure

    fig = Figure(layout="constrained")
    axes = panel_grid(fig, len(panels), cols=2, row_height=3.1, extra_height=0.9)
    xs, ys, goals = goal_grid(task, 61)
    vmax = max(float(f.distance.pairwise(np.asarray(c, dtype=np.float64).reshape(1, -1), goals).max())
               for _, f, c, _ in panels)
    for ax, (title, f, code, meant) in zip(axes, panels):
        mesh = draw_distance_map(ax, f, task, code, instruction=meant, vmax=vmax)
        ax.set_title(title)
    fig.colorbar(mesh, ax=axes, location="bottom", shrink=0.6, label="Dist_phi(c, g)")
    return save_figure(fig, save_to)


def figure_said(task, saids, *, save_to=None, cols: int = 2):
    """Typed sentences followed (:class:`goalmap.method.say.Said`), one panel each, the sentence and its score as
    the title."""
    from matplotlib.figure import Figure

    from goalmap.plots.experiments import panel_grid, wrap_text
    from goalmap.plots.style import BOOK_WIDTH_IN, save_figure

    fig = Figure(layout="constrained")
    axes = panel_grid(fig, len(saids), cols=cols, row_height=4.0, extra_height=0.2)
    for ax, said in zip(axes, saids):
        outcome = (f"refused (confidence {said.confidence:.2f})" if said.refused is not None else
                   "meaning unknown" if said.meant is None else f"{said.score:.3f} {'ok' if said.success else 'miss'}")
        title = wrap_text(f"\u201c{said.sentence}\u201d", BOOK_WIDTH_IN / cols - 0.3) + f"\n{outcome}"
        draw_said(ax, task, said, title=title)
    return save_figure(fig, save_to)


def figure_splits(rows, tasks, *, save_to=None):
    """The success rate per split of sentences, one panel per task (:func:`draw_split_bars`), one legend."""
    from matplotlib.figure import Figure

    from goalmap.plots.experiments import legend_below, panel_grid
    from goalmap.plots.style import save_figure

    fig = Figure(layout="constrained")
    axes = panel_grid(fig, len(tasks), cols=2, row_height=2.6, extra_height=0.5, ylabel="success rate")
    for ax, task in zip(axes, tasks):
        draw_split_bars(ax, rows, task)
        ax.tick_params(axis="x", labelrotation=20)
    legend_below(fig, max_cols=3)
    return save_figure(fig, save_to)


#: The colour of each task's line in :func:`figure_refusal_roc`.
TASK_COLORS = {"masspoint-goal": "#1f77b4", "masspoint-traj": "#9ecae1", "reacher-goal": "#d62728",
               "reacher-traj": "#ff9896"}


def figure_refusal_roc(rows, *, save_to=None):
    """The ROC of the confidence (:func:`goalmap.experiments.catalog.understanding.refusal_rates`), one line
    per task: the share of no-target sentences accepted against the share of held-out sentences accepted, as
    the threshold moves; a dot where the default ``min_confidence`` puts it."""
    from matplotlib.figure import Figure

    from goalmap.plots.experiments import legend_below
    from goalmap.plots.style import BOOK_WIDTH_IN, save_figure

    fig = Figure(figsize=(min(BOOK_WIDTH_IN, 5.0), 4.2), layout="constrained")
    ax = fig.add_subplot()
    for r in rows:
        color = TASK_COLORS.get(r["task"])
        ax.step(r["fpr"], r["tpr"], where="post", color=color, lw=1.6, label=f"{r['task']} (area {r['auc']:.2f})",
                gid=f"roc-{r['task']}")
        ax.plot(*r["point"], "o", color=color, ms=6, mec="black", mew=0.6, zorder=5)
    ax.plot([0, 1], [0, 1], ls=":", color="grey", lw=0.8)
    ax.set_xlim(-0.02, 1.02)
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel("no-target sentences accepted")
    ax.set_ylabel("held-out sentences accepted")
    ax.grid(True, alpha=0.3)
    legend_below(fig, max_cols=2)
    return save_figure(fig, save_to)
