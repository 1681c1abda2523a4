"""What every command shares: JSON output, one-line errors, the Rich console."""

from __future__ import annotations

import functools
import json
import math
import sys

import typer

FRAME_NOTE = "heliocentric ecliptic J2000 (SPICE ECLIPJ2000), epochs TDB"


def console():
    from rich.console import Console

    return Console(highlight=False)


def _clean(obj):
    """Make a value JSON-safe: NumPy scalars/arrays to Python, non-finite floats to None."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, np.generic):
        return _clean(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def print_json(data) -> None:
    sys.stdout.write(json.dumps(_clean(data), indent=2) + "\n")


def fail(message: str, code: int = 2) -> None:
    """Print a one-line reason on stderr and exit non-zero."""
    sys.stderr.write(f"error: {message}\n")
    raise typer.Exit(code)


def handle_errors(func):
    """Turn esail's own errors into a one-line reason and exit code 2."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from ..errors import EsailError

        try:
            return func(*args, **kwargs)
        except EsailError as exc:
            fail(str(exc))

    return wrapper
