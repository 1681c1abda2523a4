"""Writing files so that no reader sees half of one: a temporary file beside the target, then a
rename. A leaf module (no esail imports), so that any layer may use it: the solution's files,
the figures and reports, the disk cache (esail.cache)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def atomic_write(path: Path, text: str) -> None:
    """Write text to path via a temporary file and a rename, so no reader sees half a file."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a hidden temporary file beside it and a rename. Render
    first, then call this: the temporary file then lives only while the bytes are copied, so
    a kill can hardly leave one behind (and never a 0-byte one from a slow render)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=str(path.parent))
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, default_file_mode())  # mkstemp's 0600 would hide results from the group
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def default_file_mode() -> int:
    """The mode a plain open() would give a new file under the current umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask
