"""Perception service: scan -> LOMap + sector mask, obstacle encoding, congestion.

One output of each kind per scan, stamped with the scan's seq: congestion and obstacles first,
then the maps. A scan that does not decode is
counted and dropped (no output); a scan with too many unknown beams is published flagged
``degraded``.
"""

from __future__ import annotations

import os
import queue
import threading
from dataclasses import dataclass
from typing import Literal

from zenav import keys
from zenav.msg import Congestion, LoMap, Obstacles, Scan
from zenav.node import In, Out, Service, check_defer, main
from zenav.perception.core import Perception, PerceptionFront, load_perception_config


@dataclass(frozen=True)
class PerceptionServiceConfig:
    """perception: the core's config file. scan_topic: input. keep_last: process only the
    newest scan when behind (real time); false in lockstep so every tick gets its outputs.
    maps_worker: build the LOMap and mask on a thread of their own at idle CPU priority
    (Linux SCHED_IDLE), so on a busy machine the tick's critical path (the planners and the
    filter, woken by the obstacles) gets the cores first; false: on the service loop once it
    is idle. A composed process always does the latter: a second thread there would contend
    for the interpreter with the planners' handlers. mode: lockstep (evaluation, tests: each
    scan at once, for the tick waits for its sub-goal) or realtime (demo, robot).
    realtime_defer_s: in real time, start on each scan this long after it arrives, so that the
    control path (the lowlevel and the filter read the same scan) has the cores first on a
    machine with few; what perception sends feeds only the high level, which a real-time
    command does not wait for."""

    perception: str = "config/perception.yaml"
    scan_topic: str = keys.SCAN
    keep_last: bool = False
    maps_worker: bool = False
    mode: Literal["lockstep", "realtime"] = "lockstep"
    realtime_defer_s: float = 0.0

    def __post_init__(self) -> None:
        check_defer(self.mode, self.realtime_defer_s)


class PerceptionService(Service[PerceptionServiceConfig]):
    """Perception: LOMap, sector mask, obstacle encoding and congestion from each scan."""

    name = "perception"
    config_type = PerceptionServiceConfig

    @classmethod
    def ports(cls, cfg: PerceptionServiceConfig) -> tuple[list[In], list[Out]]:
        return [In(cfg.scan_topic, Scan, "on_scan", keep_last=cfg.keep_last)], [
            Out(keys.LOMAP, LoMap),
            Out(keys.OBSTACLES, Obstacles),
            Out(keys.CONGESTION, Congestion),
        ]

    def setup(self) -> None:
        self.core = Perception(load_perception_config(self.cfg.perception))
        self._jobs: queue.SimpleQueue[tuple[PerceptionFront, float, int] | None] | None = None

    def _start_worker(self) -> None:
        self._jobs = queue.SimpleQueue()
        self._worker = threading.Thread(target=self._maps_loop, name="maps", daemon=True)
        self._worker.start()

    def teardown(self) -> None:
        if self._jobs is not None:
            self._jobs.put(None)
            self._worker.join(timeout=5.0)

    def _maps_loop(self) -> None:
        """The maps worker: every scan's maps in order, at idle priority where the OS has it."""
        assert self._jobs is not None
        try:
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))  # this thread only
        except (AttributeError, OSError) as e:
            self.log.warning("maps worker runs at normal priority (no SCHED_IDLE: %s)", e)
        while (job := self._jobs.get()) is not None:
            try:
                self._maps(*job)
            except Exception as e:
                self._handler_failed("maps", e)

    def on_scan(self, scan: Scan) -> None:
        if self.cfg.mode == "realtime" and self.cfg.realtime_defer_s > 0.0:
            self.after(self.cfg.realtime_defer_s, lambda: self._front(scan))
        else:
            self._front(scan)

    def _front(self, scan: Scan) -> None:
        f = self.core.front(
            scan.ranges, scan.angle_min, scan.angle_increment, scan.range_min, scan.range_max
        )
        if f.degraded:
            self.note_error(
                self.cfg.scan_topic,
                "degraded",
                f"scan {scan.seq}: {f.invalid_fraction:.0%} of beams unknown",
            )
        t, k = scan.stamp, scan.seq
        # what the planners need on every tick first; the maps (the planner needs them only to
        # choose a sub-goal) once nothing else waits: in a composed process the planners' own
        # handlers of this tick go first
        self.publish(
            keys.CONGESTION,
            Congestion(congestion=f.congestion, update_distance=f.update_distance, stamp=t, seq=k),
        )
        self.publish(
            keys.OBSTACLES,
            Obstacles(pooled=f.pooled, points=f.points, degraded=f.degraded, stamp=t, seq=k),
        )
        if self._jobs is None and self.cfg.maps_worker and self.alone:
            self._start_worker()
        if self._jobs is not None:
            self._jobs.put((f, t, k))
        else:
            self.when_idle(lambda: self._maps(f, t, k))

    def _maps(self, f: PerceptionFront, t: float, k: int) -> None:
        lomap, mask = self.core.maps(f.ranges)
        self.publish(
            keys.LOMAP,
            LoMap(
                grids=lomap[None],
                resolution=self.core.cfg.lomap_resolution,
                mask=mask,
                invalid_fraction=f.invalid_fraction,
                degraded=f.degraded,
                stamp=t,
                seq=k,
            ),
        )


SERVICE = PerceptionService

if __name__ == "__main__":
    raise SystemExit(main(PerceptionService))
