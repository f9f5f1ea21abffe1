"""Torch's thread count, set for the length of a block."""

from __future__ import annotations

import contextlib

import torch


@contextlib.contextmanager
def torch_threads(n: int | None):
    """Run the block with ``n`` torch threads (``None``: leave as is).

    Small networks train many times faster on one thread than on several
    contended ones, so every training in goalmap defaults to one (ours).
    """
    if n is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)
