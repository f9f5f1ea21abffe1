"""Atomic file writes: a file, or a directory of files, appears complete or not at all.

Every file goalmap saves (buffers, followers, baselines, results) is written
to a temporary file in the same folder, flushed to disk, then moved into
place with ``os.replace``; an interrupted or failed write leaves the previous
file, if any, untouched. A directory (a saved follower) is written whole
under a temporary name and swapped in (:func:`replace_dir`), so the previous
save survives any failure. Temporary names carry the writer's process id, so
that what a killed writer left behind is removed by the next write
(:func:`clean_stale`). Files get the usual permissions (``0o666`` less the
umask), not ``mkstemp``'s ``0o600``.
"""

from __future__ import annotations

import ctypes
import errno
import hashlib
import io
import json
import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def clean_stale(folder, name: str) -> None:
    """Remove the temporary files and folders of ``name`` in ``folder`` whose writer has died."""
    folder = Path(folder)
    if not folder.is_dir():
        return
    for p in folder.glob(f".{name}.*.tmp"):
        try:
            pid = int(p.name[len(name) + 2:].split(".")[0])
        except ValueError:
            continue
        if pid != os.getpid() and not _alive(pid):
            shutil.rmtree(p, ignore_errors=True) if p.is_dir() else p.unlink(missing_ok=True)


#: ``errno`` values of a full disk (or quota).
FULL = (errno.ENOSPC, errno.EDQUOT)


class DiskFull(OSError):
    """A write failed for want of space; the message names the folder and says what was kept."""


@contextmanager
def atomic_writer(path):
    """A binary file object whose contents replace ``path`` when the ``with`` block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(path.parent, path.name)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, DiskFull) and exc.errno in FULL:
            raise DiskFull(exc.errno, f"no space left for {path.name} in {path.parent}: it was not written, "
                                      f"and what {path} held before is kept") from None
        raise


def write_bytes_atomic(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_writer(path) as f:
        f.write(data)


def write_json_atomic(path, data, **kwargs) -> None:
    """Write ``data`` as JSON to ``path`` atomically (``indent=1``, sorted keys unless told otherwise)."""
    kwargs = {"indent": 1, "sort_keys": True, **kwargs}
    write_bytes_atomic(path, json.dumps(data, **kwargs).encode())


def sha256_file(path) -> str:
    """The sha256 of a file's bytes, in hex."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_digests(folder, names) -> dict:
    """``{name: sha256}`` of the files ``names`` in ``folder`` (recorded beside them when saving)."""
    return {name: sha256_file(Path(folder) / name) for name in sorted(names)}


def check_digests(folder, digests: dict) -> None:
    """Raise ``ValueError`` unless every file of ``digests`` in ``folder`` has the recorded sha256."""
    for name, digest in digests.items():
        f = Path(folder) / name
        if not f.is_file():
            raise FileNotFoundError(f"missing {name} in {folder}")
        if sha256_file(f) != digest:
            raise ValueError(f"{f} is truncated or corrupted: its sha256 is not the one recorded when it was saved")


def new_dir(path) -> Path:
    """A new empty temporary folder beside ``path``, for :func:`replace_dir`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    clean_stale(path.parent, path.name)
    tmp = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp"))
    os.chmod(tmp, 0o777 & ~_umask())
    return tmp


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one step (Linux ``renameat2``); False where the system cannot."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    return fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0


def replace_dir(tmp, path) -> None:
    """Put the finished folder ``tmp`` (from :func:`new_dir`) at ``path``, replacing what was there.

    The two are swapped in one step where the system allows it (Linux), so
    ``path`` always holds a complete folder, the old or the new; elsewhere
    the old folder is moved aside first and removed last.
    """
    tmp, path = Path(tmp), Path(path)
    for f in tmp.iterdir():  # the files reach the disk before the folder takes their place
        if f.is_file():
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
    if not path.exists():
        os.rename(tmp, path)
        return
    if _exchange(tmp, path):
        shutil.rmtree(tmp)  # now the old folder
        return
    old = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp"))
    os.rmdir(old)
    os.rename(path, old)
    os.rename(tmp, path)
    shutil.rmtree(old)


def torch_save_atomic(state_dict: dict, path: Path) -> None:
    """``torch.save`` of a state dict, written atomically."""
    import torch

    with atomic_writer(path) as f:
        torch.save(state_dict, f)


def read_dir_once(path) -> dict:
    """``{name: bytes}`` of every plain file in the folder ``path``, all read through one handle on the folder.

    A folder swapped in at ``path`` while this reads (:func:`replace_dir`) does not mix in: every file comes
    from the folder that was there when the handle was opened. ``FileNotFoundError`` if the folder is gone,
    or a file vanished before it was read (that folder was removed meanwhile: read again).
    """
    import stat

    fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:
        out = {}
        for name in sorted(os.listdir(fd)):
            try:
                f = os.open(name, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0), dir_fd=fd)
            except OSError as exc:
                if isinstance(exc, FileNotFoundError):
                    raise
                continue  # a link or something else that is not a plain file
            with os.fdopen(f, "rb") as fh:
                if stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                    out[name] = fh.read()
        return out
    finally:
        os.close(fd)


def torch_load_state(path: Path, data: bytes | None = None) -> dict:
    """A state dict saved with :func:`torch_save_atomic`, read with ``weights_only=True``; finite weights only.
    ``data``: the file's bytes, already read (``path`` then only names it)."""
    import pickle
    import zipfile

    import torch

    if data is None and not path.is_file():
        raise FileNotFoundError(f"missing {path.name} in {path.parent}")
    try:
        state = torch.load(path if data is None else io.BytesIO(data), map_location="cpu", weights_only=True)
    except (RuntimeError, EOFError, zipfile.BadZipFile, pickle.UnpicklingError, OSError) as exc:
        raise ValueError(f"{path} is truncated or corrupted: {exc}") from exc
    if not isinstance(state, dict):
        raise ValueError(f"{path} does not hold a state dict")
    for key, value in state.items():
        if isinstance(value, torch.Tensor) and value.is_floating_point() and not bool(torch.isfinite(value).all()):
            raise ValueError(f"{path} is corrupted: its weights {key!r} are not finite")
    return state
