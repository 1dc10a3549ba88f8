"""The results kept between processes: read back equal, recomputed when unreadable or
when their sources change, never half-written."""

import numpy as np
import pytest

from exo.core import cache
from exo.sim import scenario
from exo.sim.domains import treadmill


def test_a_result_is_computed_once_read_back_equal_and_recomputed_when_unreadable(
    tmp_path, monkeypatch
):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    calls = []

    def compute():
        calls.append(1)
        return {"values": np.arange(5.0) / 3.0, "scalar": 2.5}

    first = cache.arrays("fits", "key", compute)
    again = cache.arrays("fits", "key", compute)
    assert len(calls) == 1
    np.testing.assert_array_equal(again["values"], first["values"])
    assert float(again["scalar"]) == 2.5
    stored = tmp_path / "hydraulic-exo" / "fits" / "key.npz"
    assert sorted(p.name for p in stored.parent.iterdir()) == ["key.npz"]  # no temporary left
    stored.write_bytes(b"not an npz")
    np.testing.assert_array_equal(cache.arrays("fits", "key", compute)["values"], first["values"])
    assert len(calls) == 2


def test_the_key_follows_the_sources_and_the_inputs(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\n")
    before = cache.digest([tmp_path], 1.8)
    assert cache.digest([tmp_path], 1.8) == before
    assert cache.digest([tmp_path], 1.7) != before
    (tmp_path / "a.py").write_text("x = 2\n")
    assert cache.digest([tmp_path], 1.8) != before


@pytest.mark.slow
def test_the_treadmill_fit_read_from_disk_equals_the_fit_computed(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    treadmill._CORRECTIONS.clear()  # the in-process copies: only the disk is to answer
    the_scenario = scenario.load("treadmill-walk", ["subject.height=1.71"])
    computed = treadmill._corrected_series(the_scenario)
    first = treadmill.stance_correction(the_scenario)  # computes and writes
    treadmill._CORRECTIONS.clear()
    read = treadmill.stance_correction(the_scenario)  # from disk
    assert list((tmp_path / "hydraulic-exo" / "treadmill-gait").iterdir())
    np.testing.assert_array_equal(read[0], computed["coefficients"])
    np.testing.assert_array_equal(first[0], computed["coefficients"])
    assert read[1] == first[1] == float(computed["travel"])
