"""The version of goalmap and the hash of its code (recorded with every result)."""

import hashlib
from functools import lru_cache
from pathlib import Path

__version__ = "0.1.0"


@lru_cache(maxsize=1)
def code_hash() -> str:
    """sha256 (12 hex digits) of the library's source files: which code made a result."""
    root = Path(__file__).resolve().parents[1]  # the goalmap package
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]
