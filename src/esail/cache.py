"""esail's disk cache: results that are expensive to compute and exactly reproducible.

Today one kind lives here: the N-body propagations of small bodies
(:class:`esail.ephemeris.perturbed.PerturbedEphemeris`), one file per integrated one-year chunk.
Every fresh process that flies to an asteroid integrates its orbit over the whole flight-time
bound (Earth -> Icarus 2033: 29 chunks, 2.5 s on the 2-core machine of 2026-12-25); from the
cache the same chunks load in milliseconds, bit for bit the same (a chunk's key is everything
its integration depends on, its starting state included).

Where: ``ESAIL_CACHE_DIR`` when set (``off``, ``0``, ``no`` or ``false`` switch the cache off),
else ``$XDG_CACHE_HOME/esail``, else ``~/.cache/esail``. Deleting the directory is always safe.
The cache never fails a solve: a directory that cannot be created or written, a file that
cannot be read or does not hold what its key says is skipped (and recomputed); files are
written to a temporary name and renamed (:func:`esail.files.atomic_write_bytes`), so a killed
process leaves no half-written entry.
Entries are pickles read back only from this directory: point ``ESAIL_CACHE_DIR`` only at a
directory you own.
"""

from __future__ import annotations

import hashlib
import os
import pickle
from pathlib import Path

from .files import atomic_write_bytes

FORMAT = 1
"""Bumped when what an entry holds changes: older entries are then never read."""

OFF = ("off", "0", "no", "false")


def directory(kind: str) -> Path | None:
    """The cache directory for ``kind`` (created), or None when the cache is off or the
    directory cannot be created."""
    value = os.environ.get("ESAIL_CACHE_DIR")
    if value is not None and value.strip().lower() in OFF:
        return None
    try:
        if value:
            root = Path(value).expanduser()
        else:
            xdg = os.environ.get("XDG_CACHE_HOME")
            root = (Path(xdg) if xdg else Path.home() / ".cache") / "esail"
        path = root / kind
        path.mkdir(parents=True, exist_ok=True)
    except (OSError, RuntimeError):  # (RuntimeError: no home directory to be found)
        return None
    return path


def key(*parts) -> str:
    """A file name for an entry identified by ``parts`` (their reprs, hashed)."""
    text = repr((FORMAT, *parts)).encode()
    return hashlib.sha256(text).hexdigest()[:40] + ".pkl"


def load(kind: str, name: str, check=None):
    """The entry ``name`` of ``kind``, or None (absent, unreadable, cache off, or ``check(entry)``
    false)."""
    folder = directory(kind)
    if folder is None:
        return None
    try:
        with open(folder / name, "rb") as fh:
            entry = pickle.load(fh)
    except Exception:  # noqa: BLE001 - a damaged or foreign entry is a miss, never an error
        return None
    if check is not None and not check(entry):
        return None
    return entry


def store(kind: str, name: str, entry) -> bool:
    """Write ``entry`` as ``name`` of ``kind`` atomically; False when it could not be written."""
    folder = directory(kind)
    if folder is None:
        return False
    try:
        atomic_write_bytes(folder / name, pickle.dumps(entry, protocol=pickle.HIGHEST_PROTOCOL))
    except Exception:  # noqa: BLE001 - a full disk or a read-only directory: no cache, no error
        return False
    return True


__all__ = ["directory", "key", "load", "store"]
