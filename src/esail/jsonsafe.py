"""Values made safe for :func:`json.dumps`, for every JSON esail writes (solution.json, the
CLI's ``--json`` output, sweep summaries)."""

from __future__ import annotations

import math


def to_jsonable(obj):
    """Make a value JSON-safe: NumPy scalars/arrays to Python, non-finite floats to None
    (JSON has no NaN or inf; ``json.dumps`` would write the non-standard ``NaN``)."""
    import numpy as np  # here, not above: the CLI imports this module at start-up, NumPy costs ~0.1 s

    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
