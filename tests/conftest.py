"""Shared fixtures: an isolated Zenoh endpoint per test, a peer session on it, and services
started as real processes (all closed at teardown)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from zenav.bus.zenoh_bus import ZenohBus
from zenav.testing import ServiceProcess, isolated_endpoint, open_test_bus


@pytest.fixture
def endpoint() -> str:
    return isolated_endpoint()


@pytest.fixture
def zbus(endpoint: str) -> Iterator[ZenohBus]:
    bus = open_test_bus(endpoint)
    try:
        yield bus
    finally:
        bus.close()


@pytest.fixture
def start_service(endpoint: str, zbus: ZenohBus) -> Iterator:
    started: list[ServiceProcess] = []

    def start(
        name: str,
        sets: tuple[str, ...] | list[str] = (),
        config: str | None = None,
        instance: str | None = None,
        wait: bool = True,
    ) -> ServiceProcess:
        sp = ServiceProcess(name, endpoint, config=config, sets=sets, instance=instance)
        started.append(sp)
        if wait:
            sp.wait_ready(zbus)
        return sp

    yield start
    for sp in started:
        sp.stop()
