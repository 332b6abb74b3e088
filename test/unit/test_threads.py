"""The second thread (physics/threads.py): which shares each thread takes, and errors."""

from __future__ import annotations

import threading
from unittest import mock

import pytest

from hump_predictor.physics import threads


def _record(size: int, entries: int, blocks: int = 1) -> dict[str, list[tuple[int, int]]]:
    seen: dict[str, list[tuple[int, int]]] = {}

    def work(lo: int, hi: int) -> None:
        seen.setdefault(threading.current_thread().name, []).append((lo, hi))

    threads.split(work, size, entries, blocks)
    return seen


def test_small_work_stays_on_this_thread_and_large_work_is_halved() -> None:
    me = threading.current_thread().name
    assert _record(10, threads.SPLIT_MIN_ENTRIES - 1) == {me: [(0, 10)]}
    halved = _record(10, threads.SPLIT_MIN_ENTRIES)
    assert halved.pop(me) == [(0, 5)]
    assert list(halved.values()) == [[(5, 10)]]  # the helper's share
    assert _record(1, threads.SPLIT_MIN_ENTRIES) == {me: [(0, 1)]}  # nothing to halve


def test_stacked_blocks_give_each_thread_half_of_every_block() -> None:
    me = threading.current_thread().name
    seen = _record(8, threads.SPLIT_MIN_ENTRIES, blocks=2)
    assert seen.pop(me) == [(0, 2), (4, 6)]
    assert list(seen.values()) == [[(2, 4), (6, 8)]]
    assert _record(7, threads.SPLIT_MIN_ENTRIES, blocks=2) == {me: [(0, 7)]}  # not equal


def test_a_share_that_fails_raises_after_both_have_ended() -> None:
    done: list[int] = []

    def work(lo: int, hi: int) -> None:
        if lo > 0:
            raise ValueError("the helper's share")
        done.append(hi)

    with mock.patch.object(threads, "SPLIT_MIN_ENTRIES", 1):
        with pytest.raises(ValueError, match="helper's share"):
            threads.split(work, 4, 4)
    assert done == [2]  # this thread's share ran too
