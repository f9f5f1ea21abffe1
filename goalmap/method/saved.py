"""A fitted follower's files: written atomically, read back with every file checked.

A saved :class:`~goalmap.method.follower.InstructionFollower` is a directory
holding ``follower.json`` (format, version, settings, sizes, curves, and the
sha256 of every other file), ``distance.pt`` and, for an encoder that learns
(``f_traj``), ``encoder.pt`` (``torch.save`` state dicts, read back with
``weights_only=True``), and ``buffer.npz``
(:meth:`goalmap.method.buffer.Buffer.save`). The files are written to a new
folder beside the target, which then replaces it in one step
(:func:`goalmap.core.io.replace_dir`): a failure at any point leaves the
previous save as it was; ``follower.json`` is written last, so a directory
without it is an unfinished save.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from goalmap.core.io import (
    FULL,
    DiskFull,
    new_dir,
    read_dir_once,
    replace_dir,
    sha256_file,
    torch_load_state,
    torch_save_atomic,
    write_bytes_atomic,
)
from goalmap.method.buffer import Buffer
from goalmap.method.distance import DistanceFunction
from goalmap.method.encoders import Encoder, get_encoder
from goalmap.method.follower_config import FollowerConfig

FORMAT_NAME = "goalmap.InstructionFollower"
FORMAT_VERSION = 2
"""Version 2 names the encoder in the saved state; version 1 files (``"kind"``) are still read."""
#: Encoder names of version-1 files, by their ``"kind"``.
V1_ENCODERS = {"goal": "final-observation", "traj": "gru-autoencoder"}


@dataclass
class SavedFollower:
    """What a saved follower's files hold (:func:`read_follower`)."""

    config: FollowerConfig
    info: dict
    distance: DistanceFunction
    encoder: Encoder
    buffer: Buffer


def write_follower(path, *, buffer: Buffer, distance: DistanceFunction, encoder: Encoder, config: FollowerConfig,
                   info: dict) -> Path:
    """Write a fitted follower's parts to the directory ``path``; returns it.

    A ``path`` that holds other files than a saved follower is refused, so
    that nothing else is ever replaced.
    """
    path = Path(path)
    if path.is_symlink():  # save into the link's target: the link itself stays the user's
        path = Path(os.path.realpath(path))
    if path.exists() and not path.is_dir():
        raise ValueError(f"path {path} exists and is not a directory")
    if path.is_dir() and any(path.iterdir()) and not (path / "follower.json").is_file():
        raise ValueError(f"path {path} holds files that are not a saved follower: give a new or empty directory")
    tmp = new_dir(path)
    try:
        buffer.save(tmp / "buffer.npz")
        torch_save_atomic(distance.net.state_dict(), tmp / "distance.pt")
        weights = encoder.weights()
        if weights is not None:
            torch_save_atomic(weights, tmp / "encoder.pt")
        header = {
            "format": FORMAT_NAME, "version": FORMAT_VERSION, "config": config.to_dict(),
            "info": info, "distance": distance.state(), "encoder": encoder.state(),
            "files": {f.name: sha256_file(f) for f in sorted(tmp.iterdir())},
        }
        text = json.dumps(header, indent=1, sort_keys=True, allow_nan=False)
        write_bytes_atomic(tmp / "follower.json", text.encode())
        replace_dir(tmp, path)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError) and exc.errno in FULL:
            kept = "the follower saved there before is kept" if (path / "follower.json").is_file() else "nothing " \
                "was written there"
            raise DiskFull(exc.errno, f"no space left to save the follower in {path}: {kept}") from None
        raise
    return path


#: The sizes a saved follower's ``info`` records: each a non-negative integer where present.
SIZES = ("n_instructions", "code_dim", "goal_dim", "param_dim", "n_demos", "buffer_entries", "buffer_steps")


def check_info(info: dict, meta) -> None:
    """Refuse an ``info`` whose sizes are not non-negative integers or whose goal bounds are not finite."""
    for key in SIZES:
        v = info.get(key)
        if key in info and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
            raise ValueError(f"{meta} is inconsistent: info.{key} must be a non-negative integer, got {v!r}")
    bounds = info.get("goal_bounds")
    if bounds is not None:
        try:
            values = [float(x) for side in bounds for x in side]
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{meta} is inconsistent: info.goal_bounds must be two lists of numbers") from exc
        if not all(math.isfinite(x) for x in values):
            raise ValueError(f"{meta} is inconsistent: info.goal_bounds must be finite, got {bounds!r}")


def read_follower(path, *, allow_version_1: bool = False) -> SavedFollower:
    """The parts of a follower written by :func:`write_follower`.

    A version-1 file records no digests of its other files, so they could be swapped unseen: it is refused
    unless ``allow_version_1``.

    ``FileNotFoundError`` for a missing directory or file, ``ValueError`` for
    a truncated, corrupted or mismatched one: a file whose sha256 is not the
    one recorded, or weights that are not finite.
    """
    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"no follower directory at {path}")
    for attempt in range(READ_ATTEMPTS):
        last = attempt == READ_ATTEMPTS - 1
        try:
            files = read_dir_once(path)  # every file once, all from one save
        except FileNotFoundError:
            if last or not path.is_dir():
                raise FileNotFoundError(f"no follower directory at {path}") from None
            continue  # the save read was replaced and removed while being read: read the new one
        try:
            return _parse_follower(path, files, allow_version_1)
        except FileNotFoundError:
            # A file missing from the listing: the folder read was an old save, replaced and being removed
            # file by file as it was listed. Read the new one; a file that stays missing is reported.
            if last:
                raise
    raise AssertionError("unreachable")


#: Reads of a follower's folder before giving up, when saves keep replacing it while it is read.
READ_ATTEMPTS = 5


def _parse_follower(path: Path, files: dict, allow_version_1: bool) -> SavedFollower:
    """A follower from the bytes of its files (:func:`read_follower`), each checked against its digest."""
    meta = path / "follower.json"
    if "follower.json" not in files:
        raise FileNotFoundError(f"no follower.json in {path} (not a saved follower, or an unfinished save)")
    try:
        header = json.loads(files["follower.json"].decode())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"{meta} is truncated or corrupted: {exc}") from exc
    if not isinstance(header, dict) or header.get("format") != FORMAT_NAME:
        raise ValueError(f"{meta} is not a saved InstructionFollower")
    if header.get("version") not in (1, FORMAT_VERSION):
        raise ValueError(f"{meta} has format version {header.get('version')!r}; this goalmap reads "
                         f"versions 1 to {FORMAT_VERSION}")
    if header["version"] == 1 and not allow_version_1:
        raise ValueError(f"{meta} has format version 1, which records no digests of its files (they could have been "
                         f"swapped): load it with allow_version_1=True if you trust it, and save it again")
    for key in ("config", "info", "distance", "encoder") + (("files",) if header["version"] >= 2 else ()):
        if not isinstance(header.get(key), dict):
            raise ValueError(f"{meta} is inconsistent: {key!r} must be a JSON object, got {header.get(key)!r}")
    check_info(header["info"], meta)
    for name, digest in header.get("files", {}).items():
        if name not in files:
            raise FileNotFoundError(f"missing {name} in {path}")
        if hashlib.sha256(files[name]).hexdigest() != digest:
            raise ValueError(f"{path / name} is truncated or corrupted: its sha256 is not the one recorded in "
                             f"follower.json")
    for name in ("buffer.npz", "distance.pt"):
        if name not in files:
            raise FileNotFoundError(f"missing {name} in {path}")
    try:
        config = FollowerConfig.from_dict(header["config"])
        distance = DistanceFunction.from_state(header["distance"],
                                               torch_load_state(path / "distance.pt", files["distance.pt"]))
        enc = header["encoder"]
        name = enc["name"] if "name" in enc else V1_ENCODERS[enc["kind"]]
        weights = torch_load_state(path / "encoder.pt", files["encoder.pt"]) if "encoder.pt" in files else None
        encoder = get_encoder(name).from_state(enc, weights)
    except FileNotFoundError:
        raise
    except (KeyError, TypeError, RuntimeError, ValueError) as exc:
        raise ValueError(f"{path} holds an inconsistent follower: {exc}") from exc
    return SavedFollower(config=config, info=header["info"], distance=distance, encoder=encoder,
                         buffer=Buffer.load(path / "buffer.npz", files["buffer.npz"]))
