"""In-process bus for unit tests: same semantics as Zenoh for what zenav uses."""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

from zenav.bus.base import (
    AliveCallback,
    Bus,
    Query,
    QueryCallback,
    SampleCallback,
    key_matches,
)


@dataclass
class _Decl:
    bus: MemoryBus
    kind: str
    key: str
    cb: object = None

    def undeclare(self) -> None:
        self.bus._undeclare(self)


@dataclass
class _MemQuery(Query):
    key: str
    payload: bytes
    replies: list[tuple[str, bytes]] = field(default_factory=list)
    done: threading.Event = field(default_factory=threading.Event)

    def reply(self, key: str, payload: bytes) -> None:
        self.replies.append((key, payload))

    def finish(self) -> None:
        self.done.set()


class MemoryBus(Bus):
    """A bus shared by whoever holds the same instance. Deliveries are synchronous."""

    def __init__(self) -> None:
        self._lock = threading.RLock()
        self._decls: list[_Decl] = []
        self.closed = False

    def _add(self, d: _Decl) -> _Decl:
        with self._lock:
            self._decls.append(d)
        return d

    def _undeclare(self, d: _Decl) -> None:
        with self._lock:
            if d in self._decls:
                self._decls.remove(d)
                if d.kind == "token":
                    self._notify_alive(d.key, False)

    def _matching(self, kind: str, key: str) -> list[_Decl]:
        with self._lock:
            return [d for d in self._decls if d.kind == kind and key_matches(d.key, key)]

    def put(self, key: str, payload: bytes, attachment: bytes | None = None) -> None:
        for d in self._matching("sub", key):
            d.cb(key, bytes(payload))  # type: ignore[operator]

    def subscribe(self, key: str, callback: SampleCallback) -> _Decl:
        return self._add(_Decl(self, "sub", key, callback))

    def queryable(self, key: str, callback: QueryCallback) -> _Decl:
        return self._add(_Decl(self, "queryable", key, callback))

    def query(self, key: str, payload: bytes, timeout: float) -> list[tuple[str, bytes]]:
        queries = []
        for d in self._matching("queryable", key):
            q = _MemQuery(key, bytes(payload))
            d.cb(q)  # type: ignore[operator]
            queries.append(q)
        deadline = time.monotonic() + timeout
        out: list[tuple[str, bytes]] = []
        for q in queries:
            q.done.wait(max(0.0, deadline - time.monotonic()))
            out.extend(q.replies)
        return out

    def _notify_alive(self, key: str, is_alive: bool) -> None:
        with self._lock:
            watchers = [d for d in self._decls if d.kind == "watch" and key_matches(d.key, key)]
        for w in watchers:
            w.cb(key, is_alive)  # type: ignore[operator]

    def token(self, key: str) -> _Decl:
        d = self._add(_Decl(self, "token", key))
        self._notify_alive(key, True)
        return d

    def alive(self, pattern: str, timeout: float = 1.0) -> list[str]:
        with self._lock:
            return sorted(
                {d.key for d in self._decls if d.kind == "token" and key_matches(pattern, d.key)}
            )

    def watch_alive(self, pattern: str, callback: AliveCallback) -> _Decl:
        d = self._add(_Decl(self, "watch", pattern, callback))
        for k in self.alive(pattern):
            callback(k, True)
        return d

    def close(self) -> None:
        with self._lock:
            decls = list(self._decls)
        for d in decls:
            d.undeclare()
        self.closed = True
