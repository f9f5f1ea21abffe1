"""The book's shared look: one colour and one label per method, used by every figure, and how figures are saved."""

from __future__ import annotations

from goalmap.envs.drawing import ARENA_COLORS, instruction_colors

__all__ = ["ARENA_COLORS", "METHOD_COLORS", "METHOD_LABELS", "VARIANT_COLORS", "instruction_colors", "method_color", "method_label",
           "save_figure"]

#: One colour per method, the same in every figure of the book (tab10 entries).
METHOD_COLORS = {
    "ours": "#1f77b4",  # tab:blue
    "ppo": "#ff7f0e",  # tab:orange
    "bc": "#2ca02c",  # tab:green
    "random": "#7f7f7f",  # tab:gray
}
#: Variants of a method in shades of its colour (the noise levels of ours; 0.1 is ours' default).
VARIANT_COLORS = {"ours-sigma0.01": "#9ecae1", "ours-sigma0.1": "#1f77b4", "ours-sigma0.5": "#08306b",
                  # the goal spaces of experiment T1 (goalmap.experiments.trajectory_goals)
                  "ours-latent": "#17becf", "ours-latent-cem": "#9467bd", "ours-points": "#8c564b",
                  "ours-latent-focus": "#e377c2", "ours-latent-shapefocus": "#7b4173",
                  # the cheaper fits of experiment C1 (goalmap.experiments.cheap_follower)
                  "ours-warm": "#bcbd22", "ours-warm-short": "#ff9896",
                  # PPO with several environments side by side (experiment C2)
                  "ppo-8envs": "#8c4a00",
                  # PPO's settings of experiment P1 (goalmap.experiments.ppo_tuning), in oranges and browns
                  "ppo-lr-x3": "#e6550d", "ppo-lr-div3": "#fdae6b", "ppo-nsteps-div4": "#a63603",
                  "ppo-ent0.01": "#fdd0a2", "ppo-lr-x3-nsteps-div4": "#7f2704"}

#: One label per method, the same in every figure and table of the book.
METHOD_LABELS = {"ours": "ours", "ppo": "PPO", "bc": "BC", "random": "random",
                 "ours-latent": "ours, latent h", "ours-latent-cem": "ours, latent h, CEM",
                 "ours-points": "ours, 8 points", "ours-latent-focus": "ours, latent h, focused GEP",
                 "ours-latent-shapefocus": "ours, latent h, GEP focused by shape",
                 "ours-warm": "ours, warm starts", "ours-warm-short": "ours, warm starts, shorter fits",
                 "ppo-8envs": "PPO, 8 environments",
                 "ppo-lr-x3": "PPO, learning rate x3", "ppo-lr-div3": "PPO, learning rate /3",
                 "ppo-nsteps-div4": "PPO, steps per update /4", "ppo-ent0.01": "PPO, entropy bonus 0.01",
                 "ppo-lr-x3-nsteps-div4": "PPO, learning rate x3, steps per update /4"}


def method_color(method: str):
    """The colour of a method (:data:`METHOD_COLORS`, :data:`VARIANT_COLORS`; another variant ``ours-...``
    takes ours')."""
    return VARIANT_COLORS.get(method) or METHOD_COLORS.get(method.split("-")[0], "#7f7f7f")


def method_label(method: str) -> str:
    """``ours-sigma0.5`` -> ``ours, sigma = 0.5``; ``ppo`` -> ``PPO`` (:data:`METHOD_LABELS`)."""
    if method.startswith("ours-sigma"):
        return "ours, $\\sigma$ = " + method.removeprefix("ours-sigma")
    return METHOD_LABELS.get(method, method)


def save_figure(fig, save_to=None):
    """Write ``fig`` to ``save_to`` + ``.png`` and ``.svg`` (``save_to`` a path without suffix; ``None``:
    nothing) and return it."""
    if save_to is not None:
        from pathlib import Path

        save_to = Path(save_to)
        save_to.parent.mkdir(parents=True, exist_ok=True)
        for suffix in (".png", ".svg"):
            fig.savefig(save_to.with_suffix(suffix), dpi=120)
    return fig
