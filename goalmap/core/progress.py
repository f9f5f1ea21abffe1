"""What the progress bars say when a loop ends before its bar's total (an early stop, a budget's remainder)."""

from __future__ import annotations

__all__ = ["early_stop_note"]


def early_stop_note(what: str, epochs_run: int, epochs: int, patience: int, best_epoch: int) -> str:
    """The line printed when a fit with early stopping stops before its last epoch (its bar stops short)."""
    return (f"{what}: stopped early after {epochs_run} of {epochs} epochs (the held-out loss had not improved for "
            f"{patience} epochs); the weights of epoch {best_epoch}, the best held-out loss, are kept")
