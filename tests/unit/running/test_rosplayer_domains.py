"""The ROS domains the node's tests take: valid, and never shared by two tests that run at
once in one suite (each pytest-xdist worker draws from a band of its own)."""

from __future__ import annotations

import pytest
from rosplayer import domain_for

NAMES = [f"test_{word}_{k}" for word in ("cycle", "flood", "signal", "clock") for k in range(40)]


@pytest.mark.parametrize("workers", [1, 2, 3, 4, 7])
def test_regression_concurrent_xdist_workers_never_share_a_ros_domain(
        workers: int, monkeypatch: pytest.MonkeyPatch) -> None:
    taken: dict[int, set[int]] = {}
    monkeypatch.setenv("PYTEST_XDIST_WORKER_COUNT", str(workers))
    for index in range(workers):
        monkeypatch.setenv("PYTEST_XDIST_WORKER", f"gw{index}")
        taken[index] = {domain_for(name) for name in NAMES}
    for index, domains in taken.items():
        assert all(1 <= d <= 100 for d in domains), domains
        for other in range(index + 1, workers):
            assert not domains & taken[other], (index, other)


def test_without_xdist_a_domain_is_in_range(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PYTEST_XDIST_WORKER_COUNT", raising=False)
    monkeypatch.delenv("PYTEST_XDIST_WORKER", raising=False)
    assert {1 <= domain_for(name) <= 100 for name in NAMES} == {True}
    assert len({domain_for(name) for name in NAMES}) > 10
