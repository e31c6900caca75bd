"""Message trace of the service runtime: when each message reached a service, when its handler
ran, and when the service published, across the processes of one machine.

Off unless ``$ZENAV_TRACE`` names a directory (``zenav bench latency`` sets it for its traced
pass). Each service then keeps, per message, four events, each ``(kind, topic, seq, t)``:

- ``recv``: the payload reached the bus callback (Zenoh's thread), before any queue;
- ``start`` / ``end``: the handler of the decoded message began / returned on the loop;
- ``pub``: the service handed a message to the bus.

``t`` is :func:`time.perf_counter`, which on Linux reads ``CLOCK_MONOTONIC``, one clock for
every process of the machine, so events of different services line up. At close each service
writes its events to ``<dir>/<instance>-<pid>.json`` (written aside, then renamed: a reader
never sees half a file). A service keeps at most ``$ZENAV_TRACE_EVENTS`` events (the newest;
no limit when unset), about 20 per tick in the navigation graph.
"""

from __future__ import annotations

import collections
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

#: Directory the traces go to; tracing is off when unset or empty.
TRACE_ENV = "ZENAV_TRACE"
#: Most events a service keeps (the newest); unset: no limit.
TRACE_EVENTS_ENV = "ZENAV_TRACE_EVENTS"

Event = tuple[str, str, int, float]


class Trace:
    """One service's events (see the module docstring). ``directory`` None: a no-op."""

    def __init__(self, directory: str | Path | None, instance: str, max_events: int | None = None):
        self.directory = Path(directory) if directory else None
        self.instance = instance
        self.events: collections.deque[Event] = collections.deque(maxlen=max_events)
        self.written = False  # write() has finished once

    @classmethod
    def from_env(cls, instance: str) -> Trace:
        n = os.environ.get(TRACE_EVENTS_ENV, "").strip()
        try:
            max_events = int(n) if n else None
        except ValueError:
            raise ValueError(f"${TRACE_EVENTS_ENV}: not a number of events: {n!r}") from None
        return cls(os.environ.get(TRACE_ENV, "").strip() or None, instance, max_events)

    @property
    def on(self) -> bool:
        return self.directory is not None

    def add(self, kind: str, topic: str, seq: int, t: float | None = None) -> None:
        self.events.append((kind, topic, seq, time.perf_counter() if t is None else t))

    def write(self) -> Path | None:
        """Write the events (no-op when off); returns the file."""
        if self.directory is None:
            return None
        self.directory.mkdir(parents=True, exist_ok=True)
        path = self.directory / f"{self.instance}-{os.getpid()}.json"
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps({"instance": self.instance, "events": list(self.events)}))
        tmp.replace(path)
        self.written = True
        return path


def read_traces(directory: str | Path) -> dict[str, list[Event]]:
    """The traces a run wrote, by service instance (one file each; a restarted service's
    files are joined in time order)."""
    out: dict[str, list[Event]] = collections.defaultdict(list)
    for f in sorted(Path(directory).glob("*.json")):
        d = json.loads(f.read_text())
        out[d["instance"]].extend(tuple(e) for e in d["events"])
    return {k: sorted(v, key=lambda e: e[3]) for k, v in out.items()}


def timeline(
    traces: dict[str, list[Event]], origin: dict[int, float], ticks: set[int] | None = None
) -> list[dict[str, Any]]:
    """Every (service, event kind, topic) as milliseconds after its tick's origin (e.g. when
    the tick's scan was published), over the ticks in ``ticks`` (default: all in ``origin``):
    rows ``{service, kind, topic, median, p90, n}`` in the order of their medians."""
    by: dict[tuple[str, str, str], list[float]] = collections.defaultdict(list)
    for svc, events in traces.items():
        for kind, topic, seq, t in events:
            if seq in origin and (ticks is None or seq in ticks):
                by[(svc, kind, topic)].append((t - origin[seq]) * 1e3)
    rows = [
        {
            "service": s,
            "kind": k,
            "topic": tp,
            "median": float(np.median(v)),
            "p90": float(np.percentile(v, 90)),
            "n": len(v),
        }
        for (s, k, tp), v in by.items()
    ]
    return sorted(rows, key=lambda r: (r["median"], r["service"], r["kind"]))


def timeline_table(steps: list[dict[str, Any]], origin: str = "scan") -> list[str]:
    """Markdown lines of a :func:`timeline` (ms after the tick's ``origin`` topic was
    published): one row per message a service received (when it reached the process, when its
    handler began and ended) or published, in time order; none for an empty timeline."""
    if not steps:
        return []
    at = {(r["service"], r["kind"], r["topic"]): r for r in steps}
    rows = []
    for (svc, kind, topic), r in at.items():
        if kind == "recv":
            start, end = at.get((svc, "start", topic)), at.get((svc, "end", topic))
            cells = " | ".join(f"{x['median']:.2f}" if x else "-" for x in (r, start, end))
            p90 = (end or r)["p90"]
            rows.append((r["median"], f"| {svc} | gets `{topic}` | {cells} | {p90:.2f} |"))
        elif kind == "pub":
            rows.append(
                (
                    r["median"],
                    f"| {svc} | publishes `{topic}` | {r['median']:.2f} | | | {r['p90']:.2f} |",
                )
            )
    return [
        f"Medians in ms after the tick's `{origin}` was published (p90: of the row's last "
        "event). Each service stamps every message as it reaches the process (Zenoh's thread), "
        "as its handler begins and ends on the service's loop, and as it publishes "
        "(`zenav/trace.py`).",
        "",
        "| service | message | reached the process / published | handler begins | handler ends | p90 |",
        "|---|---|---|---|---|---|",
        *[line for _, line in sorted(rows)],
    ]


def origins(traces: dict[str, list[Event]], topic: str) -> dict[int, float]:
    """Each tick's origin: when ``topic`` of that seq was first published (e.g. ``scan`` by
    the sim or the robot's driver; a tick published again, as the lockstep sim resends one,
    keeps its first time). Ticks starting over (a second episode) are an error: the ticks of
    the two would not line up."""
    out: dict[int, float] = {}
    for svc, events in traces.items():
        last = -1
        for kind, tp, seq, t in events:
            if kind != "pub" or tp != topic:
                continue
            if seq < last:
                raise ValueError(
                    f"{svc} published {topic!r} with seq {seq} after {last}: the trace holds "
                    "several episodes (trace one at a time)"
                )
            last = seq
            out[seq] = min(t, out.get(seq, t))
    return out
