"""The garbage collector paced between ticks: off while the loop runs, run by ``collect()``."""

from __future__ import annotations

import gc
from collections.abc import Iterator

import pytest

from susano_ai.service.gcpace import GcPacer


@pytest.fixture(autouse=True)
def _restore_gc() -> Iterator[None]:
    enabled, threshold = gc.isenabled(), gc.get_threshold()
    yield
    gc.set_threshold(*threshold)
    gc.unfreeze()
    if enabled:
        gc.enable()
    else:
        gc.disable()


def _cycles(n: int) -> None:
    for _ in range(n):
        a: list[object] = []
        a.append(a)  # garbage only the cycle collector can free


def test_inside_the_pacer_only_collect_runs_the_collector() -> None:
    gc.enable()
    gc.set_threshold(100, 10, 10)
    with GcPacer() as pacer:
        assert not gc.isenabled()
        assert gc.get_freeze_count() > 0  # start-up's objects are out of the collector's way
        _cycles(500)
        assert sum(pacer.stats.collections) == 0  # nothing collected on its own
        assert gc.get_count()[0] > 100
        pacer.collect()
        assert pacer.stats.collections[0] == 1 and gc.get_count()[0] < 100
        pacer.collect()  # below every threshold: nothing to do
        assert sum(pacer.stats.collections) == 1
        assert pacer.stats.pause_ns_max > 0
    assert gc.isenabled() and gc.get_freeze_count() == 0


def test_the_oldest_generation_due_is_collected_with_the_younger_ones() -> None:
    gc.set_threshold(50, 2, 2)
    with GcPacer() as pacer:
        for _ in range(60):
            _cycles(200)
            pacer.collect()
    n = pacer.stats.collections
    assert n[0] > 0 and n[1] > 0 and n[2] > 0
    assert n[0] > n[1] >= n[2]


def test_disabled_it_changes_nothing() -> None:
    gc.enable()
    with GcPacer(enabled=False) as pacer:
        assert gc.isenabled() and gc.get_freeze_count() == 0
        _cycles(2000)
        pacer.collect()
    assert pacer.stats.collections == [0, 0, 0]


def test_a_collector_that_was_off_stays_off() -> None:
    gc.disable()
    with GcPacer():
        pass
    assert not gc.isenabled()
