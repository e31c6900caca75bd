"""The bus seam: what a service needs from the middleware, and nothing more.

Two implementations: :class:`~zenav.bus.zenoh_bus.ZenohBus` (the real one) and
:class:`~zenav.bus.memory.MemoryBus` (in-process, for unit tests of a service's logic).
Callbacks run on the bus's own threads: they must only hand data over (e.g. to a queue),
never block or call the bus.
"""

from __future__ import annotations

import abc
import fnmatch
from collections.abc import Callable
from typing import Protocol

SampleCallback = Callable[[str, bytes], None]
AliveCallback = Callable[[str, bool], None]


class Handle(Protocol):
    """Something declared on the bus that can be undeclared."""

    def undeclare(self) -> None: ...


class Query(abc.ABC):
    """A query received by a queryable; reply from any thread, then :meth:`finish`."""

    key: str
    payload: bytes

    @abc.abstractmethod
    def reply(self, key: str, payload: bytes) -> None:
        """Send one reply."""

    @abc.abstractmethod
    def finish(self) -> None:
        """Signal that no more replies follow."""


QueryCallback = Callable[[Query], None]


class Bus(abc.ABC):
    """Publish/subscribe, query/queryable and liveliness over key expressions."""

    @abc.abstractmethod
    def put(self, key: str, payload: bytes, attachment: bytes | None = None) -> None:
        """Publish ``payload`` on ``key`` (with ``attachment`` where the bus carries one)."""

    @abc.abstractmethod
    def subscribe(self, key: str, callback: SampleCallback) -> Handle:
        """Call ``callback(key, payload)`` for each sample matching ``key``."""

    @abc.abstractmethod
    def queryable(self, key: str, callback: QueryCallback) -> Handle:
        """Call ``callback(query)`` for each query matching ``key``."""

    @abc.abstractmethod
    def query(self, key: str, payload: bytes, timeout: float) -> list[tuple[str, bytes]]:
        """Send a query and collect the replies (blocks up to ``timeout`` seconds)."""

    @abc.abstractmethod
    def token(self, key: str) -> Handle:
        """Declare a liveliness token; it disappears when undeclared or when the bus closes."""

    @abc.abstractmethod
    def alive(self, pattern: str, timeout: float = 1.0) -> list[str]:
        """Keys of the liveliness tokens currently matching ``pattern``."""

    @abc.abstractmethod
    def watch_alive(self, pattern: str, callback: AliveCallback) -> Handle:
        """Call ``callback(key, is_alive)`` for tokens appearing and vanishing (with history)."""

    @abc.abstractmethod
    def close(self) -> None:
        """Undeclare everything and close the session."""

    def __enter__(self) -> Bus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def key_matches(pattern: str, key: str) -> bool:
    """Zenoh key-expression matching: ``*`` is one chunk, ``**`` any number of chunks."""
    p, k = pattern.split("/"), key.split("/")

    def match(i: int, j: int) -> bool:
        if i == len(p):
            return j == len(k)
        if p[i] == "**":
            return any(match(i + 1, jj) for jj in range(j, len(k) + 1))
        if j == len(k):
            return False
        if p[i] == "*" or fnmatch.fnmatchcase(k[j], p[i].replace("$*", "*")):
            return match(i + 1, j + 1)
        return False

    return match(0, 0)
