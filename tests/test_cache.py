"""The disk cache (esail.cache): N-body chunks integrated once load bit for bit the same, and a
cache that is off, damaged or unwritable never changes an answer or fails a solve."""

from __future__ import annotations

import numpy as np
import pytest

from esail import cache
from esail.ephemeris import catalog
from esail.ephemeris.perturbed import CACHE_KIND, perturbed
from esail.units import DAY_S, JULIAN_YEAR_DAYS

YEAR_S = JULIAN_YEAR_DAYS * DAY_S


def _states(body):
    """States over 1.5 years after the elements' epoch (two one-year chunks)."""
    et = body.epoch_et + np.linspace(0.05, 1.5, 40) * YEAR_S
    return np.hstack(body.state(et))


def _fresh():
    return perturbed(catalog.find("didymos"))


def test_a_second_body_loads_the_chunks_and_agrees_to_the_last_bit(tmp_path, monkeypatch):
    monkeypatch.setenv("ESAIL_CACHE_DIR", str(tmp_path))
    first = _fresh()
    integrated = _states(first)
    assert [s.cached for s in first.segments] == [False, False]
    assert len(list((tmp_path / CACHE_KIND).glob("*.pkl"))) == 2
    second = _fresh()
    loaded = _states(second)
    assert [s.cached for s in second.segments] == [True, True]
    np.testing.assert_array_equal(loaded, integrated)
    monkeypatch.setenv("ESAIL_CACHE_DIR", "off")
    third = _fresh()
    np.testing.assert_array_equal(_states(third), integrated)
    assert not any(s.cached for s in third.segments)


def test_another_model_is_another_entry(tmp_path, monkeypatch):
    """The key holds what the integration depends on: without the relativistic term the
    chunks are integrated anew, not read from the other model's."""
    monkeypatch.setenv("ESAIL_CACHE_DIR", str(tmp_path))
    with_gr = _states(_fresh())
    body = perturbed(catalog.find("didymos"), relativity=False)
    without = _states(body)
    assert not any(s.cached for s in body.segments)
    assert not np.array_equal(with_gr, without)
    assert len(list((tmp_path / CACHE_KIND).glob("*.pkl"))) == 4


def test_a_damaged_entry_is_recomputed_and_replaced(tmp_path, monkeypatch):
    monkeypatch.setenv("ESAIL_CACHE_DIR", str(tmp_path))
    reference = _states(_fresh())
    entries = sorted((tmp_path / CACHE_KIND).glob("*.pkl"))
    entries[0].write_bytes(b"\x80\x04not a pickle")
    entries[1].write_bytes(b"")
    again = _fresh()
    np.testing.assert_array_equal(_states(again), reference)
    assert not any(s.cached for s in again.segments)
    # Rewritten whole: the next body loads both.
    last = _fresh()
    np.testing.assert_array_equal(_states(last), reference)
    assert [s.cached for s in last.segments] == [True, True]
    assert not list((tmp_path / CACHE_KIND).glob(".*"))  # (no temporary file left)


def test_an_unusable_cache_directory_is_no_error(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("ESAIL_CACHE_DIR", str(blocker / "cache"))
    assert cache.directory(CACHE_KIND) is None
    assert not cache.store(CACHE_KIND, "x.pkl", {"a": 1})
    assert cache.load(CACHE_KIND, "x.pkl") is None
    body = _fresh()
    monkeypatch.setenv("ESAIL_CACHE_DIR", "off")
    np.testing.assert_array_equal(_states(body), _states(_fresh()))


@pytest.mark.parametrize("value", ["off", "0", "no", "FALSE"])
def test_the_cache_can_be_switched_off(value, monkeypatch):
    monkeypatch.setenv("ESAIL_CACHE_DIR", value)
    assert cache.directory(CACHE_KIND) is None


def test_without_esail_cache_dir_the_cache_follows_xdg(tmp_path, monkeypatch):
    monkeypatch.delenv("ESAIL_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.directory(CACHE_KIND) == tmp_path / "xdg" / "esail" / CACHE_KIND


def test_no_home_directory_means_no_cache_not_an_error(monkeypatch):
    from pathlib import Path

    def nowhere(cls=None):
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.delenv("ESAIL_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setattr(Path, "home", classmethod(nowhere))
    assert cache.directory(CACHE_KIND) is None
    assert cache.load(CACHE_KIND, "x.pkl") is None
