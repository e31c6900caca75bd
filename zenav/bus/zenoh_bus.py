"""The real bus: an Eclipse Zenoh session.

Never fork after opening (start children with ``subprocess``); close the session (``with`` or
:meth:`ZenohBus.close`) so callback subscribers do not hang interpreter exit.
"""

from __future__ import annotations

import contextlib
import json
import os
import threading
from pathlib import Path
from typing import Any

import zenoh

from zenav.bus.base import AliveCallback, Bus, Query, QueryCallback, SampleCallback
from zenav.config import project_path
from zenav.errors import ConfigError

#: Default Zenoh config: local peer, multicast scouting off, ephemeral loopback listener.
DEFAULT_ZENOH_CONFIG = "config/zenoh/local.json5"

#: TLS settings that name files. Relative names are looked up in the certificate folder:
#: ``$ZENAV_CERTS`` when set, else ``certs/`` in the project (``zenav certs`` writes there).
TLS_FILE_KEYS = (
    "root_ca_certificate",
    "listen_private_key",
    "listen_certificate",
    "connect_private_key",
    "connect_certificate",
)
CERTS_ENV = "ZENAV_CERTS"


def certs_dir() -> Path:
    return Path(os.environ[CERTS_ENV]) if os.environ.get(CERTS_ENV) else project_path("certs")


def _resolve_tls_files(conf: zenoh.Config, source: str) -> None:
    """Point the TLS file settings at the certificate folder; a missing file is a clear error."""
    d = certs_dir()
    for k in TLS_FILE_KEYS:
        path = f"transport/link/tls/{k}"
        name = json.loads(conf.get_json(path))
        if not name:
            continue
        f = Path(name) if Path(name).is_absolute() else d / name
        if not f.is_file():
            raise ConfigError(
                source,
                path.replace("/", "."),
                f"{f} not found: make the keys with `zenav certs` (or set {CERTS_ENV})",
            )
        conf.insert_json5(path, json.dumps(str(f)))


def zenoh_config(
    path: str | Path | None = None,
    *,
    connect: list[str] | None = None,
    listen: list[str] | None = None,
    mode: str | None = None,
    overrides: dict[str, Any] | None = None,
) -> zenoh.Config:
    """Build a Zenoh config from a json5 file plus command-line overrides.

    ``connect`` / ``listen`` replace the file's endpoint lists when given; ``overrides`` maps
    Zenoh config paths (``"scouting/multicast/enabled"``) to values.
    """
    p = project_path(path or DEFAULT_ZENOH_CONFIG)
    try:
        conf = zenoh.Config.from_file(str(p))
    except Exception as e:
        raise ConfigError(str(path or p), "", f"not a valid Zenoh config: {e}") from e
    items: dict[str, Any] = dict(overrides or {})
    if mode is not None:
        items["mode"] = mode
    if connect is not None:
        items["connect/endpoints"] = list(connect)
    if listen is not None:
        items["listen/endpoints"] = list(listen)
    for k, v in items.items():
        try:
            conf.insert_json5(k, json.dumps(v))
        except Exception as e:
            raise ConfigError(str(path or p), k, f"rejected by Zenoh: {e}") from e
    _resolve_tls_files(conf, str(path or p))
    return conf


class _ZQuery(Query):
    def __init__(self, q: zenoh.Query) -> None:
        self._q: zenoh.Query | None = q
        self.key = str(q.key_expr)
        self.payload = q.payload.to_bytes() if q.payload is not None else b""

    def reply(self, key: str, payload: bytes) -> None:
        if self._q is not None:
            self._q.reply(key, payload)

    def finish(self) -> None:
        if self._q is not None:
            self._q.drop()
            self._q = None


class _Undeclarer:
    def __init__(self, obj: Any) -> None:
        self._obj = obj

    def undeclare(self) -> None:
        if self._obj is not None:
            with contextlib.suppress(Exception):  # already gone with the session
                self._obj.undeclare()
            self._obj = None


class _LocalSub:
    """A subscriber of a ``local`` bus: the Zenoh one (remote samples) and its local route."""

    def __init__(self, bus: ZenohBus, entry: tuple[zenoh.KeyExpr, SampleCallback], sub: Any):
        self._bus, self._entry, self._sub = bus, entry, sub

    def undeclare(self) -> None:
        self._bus._drop_local(self._entry)
        self._sub.undeclare()


class ZenohBus(Bus):
    """A :class:`Bus` over one Zenoh session.

    ``local=True`` (a composed process): a put reaches this session's own subscribers
    synchronously, on the putting thread, and Zenoh delivers only what other sessions put to
    them; so the services of one process hand each other messages in the order they publish,
    without a thread hop. Their callbacks only enqueue, as bus callbacks must."""

    def __init__(self, config: zenoh.Config, local: bool = False) -> None:
        self.session = zenoh.open(config)
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._lock = threading.Lock()
        self._decls: list[_Undeclarer] = []
        self._closed = False
        self._local = local
        self._subs: list[tuple[zenoh.KeyExpr, SampleCallback]] = []
        self._routes: dict[str, list[SampleCallback]] = {}  # key -> this session's subscribers

    def _keep(self, obj: Any) -> _Undeclarer:
        u = _Undeclarer(obj)
        self._decls.append(u)
        return u

    def put(self, key: str, payload: bytes, attachment: bytes | None = None) -> None:
        with self._lock:
            pub = self._pubs.get(key)
            if pub is None:
                pub = self._pubs[key] = self.session.declare_publisher(key)
        pub.put(payload, attachment=attachment)
        if self._local:
            with self._lock:
                route = self._routes.get(key)
                if route is None:
                    ke = zenoh.KeyExpr(key)
                    route = self._routes[key] = [cb for k, cb in self._subs if k.intersects(ke)]
            for cb in route:
                cb(key, payload)

    def subscribe(self, key: str, callback: SampleCallback) -> _Undeclarer:
        def on_sample(s: zenoh.Sample) -> None:
            callback(str(s.key_expr), s.payload.to_bytes())

        if not self._local:
            return self._keep(self.session.declare_subscriber(key, on_sample))
        entry = (zenoh.KeyExpr(key), callback)
        sub = self.session.declare_subscriber(key, on_sample, allowed_origin=zenoh.Locality.REMOTE)
        with self._lock:
            self._subs.append(entry)
            self._routes.clear()
        return self._keep(_LocalSub(self, entry, sub))

    def _drop_local(self, entry: tuple[zenoh.KeyExpr, SampleCallback]) -> None:
        with self._lock:
            if entry in self._subs:
                self._subs.remove(entry)
            self._routes.clear()

    def queryable(self, key: str, callback: QueryCallback) -> _Undeclarer:
        return self._keep(self.session.declare_queryable(key, lambda q: callback(_ZQuery(q))))

    def query(self, key: str, payload: bytes, timeout: float) -> list[tuple[str, bytes]]:
        out = []
        for r in self.session.get(key, payload=payload, timeout=timeout):
            if r.ok is not None:
                out.append((str(r.ok.key_expr), r.ok.payload.to_bytes()))
        return out

    def token(self, key: str) -> _Undeclarer:
        return self._keep(self.session.liveliness().declare_token(key))

    def alive(self, pattern: str, timeout: float = 1.0) -> list[str]:
        keys = set()
        for r in self.session.liveliness().get(pattern, timeout=timeout):
            if r.ok is not None:
                keys.add(str(r.ok.key_expr))
        return sorted(keys)

    def watch_alive(self, pattern: str, callback: AliveCallback) -> _Undeclarer:
        def on_sample(s: zenoh.Sample) -> None:
            callback(str(s.key_expr), s.kind == zenoh.SampleKind.PUT)

        sub = self.session.liveliness().declare_subscriber(pattern, on_sample, history=True)
        return self._keep(sub)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for d in reversed(self._decls):
            d.undeclare()
        for p in self._pubs.values():
            with contextlib.suppress(Exception):
                p.undeclare()
        self._pubs.clear()
        self.session.close()
