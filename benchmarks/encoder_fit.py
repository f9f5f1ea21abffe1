"""Training ``f_traj``: the GRU encoder read after each row's last valid step, against packing.

The trajectory autoencoder's encoder once ran over a ``pack_padded_sequence``
of the trajectories (the named baseline, :func:`packed_encode` below, the
library's code before). It now runs over the padded rows and reads each row's
state after its last valid step (``Seq2SeqAutoencoder.encode``): a forward
GRU's state there does not depend on the padding after it, so both give the
same codes, and training agrees to float rounding.

For each trajectory task: the same fit (a GEP buffer of ``--steps`` steps,
``--epochs`` epochs of the default settings, seed 0) with each encoder, in
this process, alternating, ``--repeats`` times. Printed: the median wall time
of each, their ratio, and the largest difference of the fitted weights.

    python benchmarks/encoder_fit.py [--steps 100000] [--epochs 10] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
import torch
from torch.nn.utils.rnn import pack_padded_sequence

import goalmap
from goalmap.method.autoencoder import AutoencoderConfig, Seq2SeqAutoencoder, TrajectoryEncoder
from goalmap.method.exploration import explore


def packed_encode(self, x, lengths):
    """The baseline: the encoder over a packed sequence of the valid steps."""
    packed = pack_padded_sequence(x, (lengths + 1).cpu(), batch_first=True, enforce_sorted=False)
    _, h = self.encoder(packed)
    return self.to_latent(h[0])


def fit(trajectories, bounds, config, encode):
    original = Seq2SeqAutoencoder.encode
    Seq2SeqAutoencoder.encode = encode
    try:
        t = time.perf_counter()
        enc = TrajectoryEncoder.fit(trajectories, bounds, config=config, seed=0)
        return time.perf_counter() - t, enc
    finally:
        Seq2SeqAutoencoder.encode = original


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    torch.set_num_threads(1)
    for name in ("masspoint-traj", "reacher-traj"):
        task = goalmap.make_task(name)
        trajectories = explore(task, args.steps, seed=0).trajectories()
        config = replace(AutoencoderConfig(), epochs=args.epochs, patience=args.epochs)  # a fixed number of epochs
        times = {"packed (baseline)": [], "last valid step": []}
        fitted = {}
        for r in range(args.repeats):
            order = list(times) if r % 2 == 0 else list(times)[::-1]
            for label in order:
                encode = packed_encode if label.startswith("packed") else Seq2SeqAutoencoder.encode
                seconds, fitted[label] = fit(trajectories, task.obs_bounds, config, encode)
                times[label].append(seconds)
        a, b = (fitted[k].model.state_dict() for k in times)
        diff = max(float((a[k] - b[k]).abs().max()) for k in a)
        base, new = (float(np.median(v)) for v in times.values())
        print(f"{name}: {len(trajectories):,} trajectories of {trajectories.obs.shape[1]} steps (at most "
              f"{config.max_trajectories:,} trained on), {args.epochs} epochs")
        print(f"  packed (baseline)   median {base:6.2f} s")
        print(f"  last valid step     median {new:6.2f} s   ratio baseline / new: {base / new:.2f}")
        print(f"  largest weight difference after the fit: {diff:.1e}")


if __name__ == "__main__":
    main()
