"""The one local executor (``sim.pool.imap``) that campaigns and studies share."""
from __future__ import annotations

import itertools

import pytest

from heli_ft_control.sim.pool import WINDOW_PER_JOB, imap


def _square(x: int) -> int:
    return x * x


def _fail_at_3(x: int) -> int:
    if x == 3:
        raise RuntimeError("task 3 failed")
    return x


@pytest.mark.parametrize("jobs", [1, 2])
def test_ordered_results_come_in_the_tasks_order(jobs):
    assert list(imap(_square, range(20), jobs)) == [(i, i * i) for i in range(20)]


def test_unordered_results_are_every_task_once():
    got = list(imap(_square, range(30), 2, ordered=False))
    assert sorted(got) == [(i, i * i) for i in range(30)]


@pytest.mark.parametrize("jobs", [1, 2])
def test_tasks_are_consumed_lazily_so_memory_is_bounded_in_the_number_of_runs(jobs):
    taken = []

    def tasks():
        for i in itertools.count():          # endless: only what is in flight is ever drawn
            taken.append(i)
            yield i
    for n, (t, r) in enumerate(imap(_square, tasks(), jobs)):
        if n == 9:
            break
    assert len(taken) <= 10 + WINDOW_PER_JOB * jobs


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_task_that_raises_ends_the_iteration_with_its_error(jobs):
    with pytest.raises(RuntimeError, match="task 3 failed"):
        list(imap(_fail_at_3, range(10), jobs))


def test_jobs_below_one_is_refused():
    with pytest.raises(ValueError, match="jobs must be >= 1"):
        list(imap(_square, range(3), 0))
