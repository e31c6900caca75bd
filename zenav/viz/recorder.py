"""Recording and replay of zenav topics in MCAP, the robotics log format (readable in Foxglove
and by the ``mcap`` library).

Each Zenoh key becomes an MCAP channel (topic = the key, message encoding ``msgpack``, schema
named after the zenav message type, e.g. ``zenav.scan``); log time is the wall-clock receive
time [ns], publish time the message's own stamp [ns] when it has one.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import msgpack
from mcap.reader import make_reader
from mcap.writer import Writer

from zenav.bus.base import Bus

ENCODING = "msgpack"


def _tag_and_stamp(payload: bytes) -> tuple[str, int]:
    try:
        d = msgpack.unpackb(payload, raw=False)
        tag = str(d.get("_t", "")) if isinstance(d, dict) else ""
        stamp = d.get("stamp", 0.0) if isinstance(d, dict) else 0.0
        return tag, int(float(stamp) * 1e9) if isinstance(stamp, int | float) else 0
    except Exception:
        return "", 0


class Recorder:
    """Records every sample matching ``keys`` from a bus into an MCAP file.

    Bus callbacks only enqueue; a writer thread owns the file. ``close()`` finishes it (the
    file is written under a temporary name and renamed, so a crash never leaves half a log).
    """

    def __init__(self, bus: Bus, keys: list[str], out: str | Path) -> None:
        self.out = Path(out)
        self.out.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.out.with_suffix(self.out.suffix + ".part")
        self._f: BinaryIO = self._tmp.open("wb")
        self._w = Writer(self._f)
        self._w.start(profile="", library="zenav")
        self._q: queue.SimpleQueue[tuple[str, bytes, int] | None] = queue.SimpleQueue()
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self.counts: Counter[str] = Counter()
        self._thread = threading.Thread(target=self._run, name="mcap-writer", daemon=True)
        self._thread.start()
        self._handles = [bus.subscribe(k, self._on) for k in keys]

    def _on(self, key: str, payload: bytes) -> None:
        self._q.put((key, payload, time.time_ns()))

    def _run(self) -> None:
        while True:
            item = self._q.get()
            if item is None:
                return
            key, payload, t = item
            ch = self._channels.get(key)
            tag, stamp = _tag_and_stamp(payload)
            if ch is None:
                name = f"zenav.{tag or 'unknown'}"
                sid = self._schemas.get(name)
                if sid is None:
                    sid = self._schemas[name] = self._w.register_schema(
                        name=name, encoding="", data=b""
                    )
                ch = self._channels[key] = self._w.register_channel(
                    topic=key, message_encoding=ENCODING, schema_id=sid
                )
            self._w.add_message(
                channel_id=ch,
                log_time=t,
                data=payload,
                publish_time=stamp or t,
                sequence=self.counts[key],
            )
            self.counts[key] += 1

    def close(self) -> Counter[str]:
        """Stop recording, finish the file; return the message count per key."""
        for h in self._handles:
            h.undeclare()
        self._q.put(None)
        self._thread.join(timeout=10)
        self._w.finish()
        self._f.close()
        self._tmp.replace(self.out)
        return self.counts


@dataclass(frozen=True)
class Record:
    """One recorded message: key, payload, log time [ns]."""

    key: str
    payload: bytes
    log_time: int


def read_mcap(path: str | Path, keys: list[str] | None = None) -> Iterator[Record]:
    """The recorded messages in log-time order (optionally only some keys)."""
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages(
            topics=keys, log_time_order=True
        ):
            yield Record(channel.topic, bytes(message.data), int(message.log_time))


def channel_counts(path: str | Path) -> dict[str, int]:
    """Message count per channel topic, from the MCAP summary."""
    with open(path, "rb") as f:
        r = make_reader(f)
        summary = r.get_summary()
        assert summary is not None and summary.statistics is not None
        return {
            summary.channels[cid].topic: n
            for cid, n in summary.statistics.channel_message_counts.items()
        }


def replay(
    bus: Bus,
    path: str | Path,
    rate: float = 1.0,
    keys: list[str] | None = None,
    stop: threading.Event | None = None,
) -> int:
    """Republish a recording with its original timing divided by ``rate`` (0: as fast as
    possible). Returns the number of messages sent."""
    t0_log: int | None = None
    t0 = time.perf_counter()
    n = 0
    for rec in read_mcap(path, keys):
        if stop is not None and stop.is_set():
            break
        if t0_log is None:
            t0_log = rec.log_time
        if rate > 0:
            due = t0 + (rec.log_time - t0_log) / 1e9 / rate
            wait = due - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
        bus.put(rec.key, rec.payload)
        n += 1
    return n
