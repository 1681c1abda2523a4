"""Shared physical tolerances (skyfield's habit: tolerances in physical units, not bare 1e-6)."""

from esail.units import AU_KM, VU_KM_S

ONE_METER_AU = 1e-3 / AU_KM
ONE_KM_AU = 1.0 / AU_KM
ONE_MM_S_VU = 1e-6 / VU_KM_S
ONE_M_S_VU = 1e-3 / VU_KM_S

from hypothesis import settings

import os

# Timings on a loaded 2-core CI machine are not what these properties test. The examples are
# derandomized so that a fresh clone runs the same ones as the last green run (a random one
# once failed a fresh clone's suite by 1 %: the Kepler round trip, fixed); to explore new
# examples, run with ESAIL_HYPOTHESIS=explore.
settings.register_profile("esail", deadline=None, max_examples=100, derandomize=True)
settings.register_profile("explore", deadline=None, max_examples=100)
settings.load_profile("explore" if os.environ.get("ESAIL_HYPOTHESIS") == "explore" else "esail")


def assert_structured_derivatives_match(nlp, w0, ref, lam):
    """A Bezier NLP's assembled Jacobian and Hessian of the Lagrangian (``nlp["options"]``)
    equal CasADi's own at the point ``w0`` with parameters ``ref`` and multipliers ``lam``."""
    import casadi as ca
    import numpy as np

    x, p, g = nlp["nlp"]["x"], nlp["nlp"]["p"], nlp["nlp"]["g"]
    J_auto = np.asarray(ca.Function("j", [x, p], [ca.jacobian(g, x)])(w0, ref))
    J_mine = np.asarray(nlp["options"]["jac_g"](w0, ref)[1])
    np.testing.assert_allclose(J_mine, J_auto, rtol=1e-10, atol=1e-10 * np.abs(J_auto).max())
    H_auto = np.asarray(ca.Function("h", [x, p], [ca.triu(ca.hessian(ca.dot(ca.DM(lam), g), x)[0])])(w0, ref))
    H_mine = np.asarray(nlp["options"]["hess_lag"](w0, ref, 1.0, lam))
    np.testing.assert_allclose(H_mine, H_auto, rtol=1e-10, atol=1e-10 * np.abs(H_auto).max())

# The suite runs against a disk cache of its own (esail.cache), empty at the start: it never
# reads or fills the user's ~/.cache/esail, and every run integrates what it needs as a fresh
# machine would (the cache's own tests point ESAIL_CACHE_DIR elsewhere).
import atexit
import shutil
import tempfile

os.environ["ESAIL_CACHE_DIR"] = tempfile.mkdtemp(prefix="esail-test-cache-")
atexit.register(shutil.rmtree, os.environ["ESAIL_CACHE_DIR"], True)


import pytest  # noqa: E402


@pytest.fixture
def default_sigint():
    """Python's own SIGINT handler for the test, whatever the suite was started with: a command
    started with ``&`` from a script (a non-interactive shell) inherits SIGINT ignored, which
    ``esail.budget`` and the Dask runner then rightly restore, and tests asserting that the
    default handler is back saw SIG_IGN (a fresh clone's ``make test`` run that way,
    2026-12-25)."""
    import signal

    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)
