"""Robot-side observer for the split tests: one JSON line per sim truth, odometry, safe command
and navigation status, stamped with this machine's monotonic clock, flushed as it goes.

    python tests/split_probe.py --zenoh config/zenoh/robot_node.json5 --connect EP --out F
"""

from __future__ import annotations

import argparse
import json
import signal
import threading
import time

from zenav import keys
from zenav.bus.zenoh_bus import ZenohBus, zenoh_config
from zenav.msg import NavStatus, Odom, SafeTwist, SimTruth, decode


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--zenoh", required=True)
    p.add_argument("--connect", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--ns", default="tb3")
    a = p.parse_args()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    lock = threading.Lock()
    out = open(a.out, "a")  # noqa: SIM115 - closed below

    def write(rec: dict[str, object]) -> None:
        rec["wall"] = time.monotonic()
        with lock:
            out.write(json.dumps(rec) + "\n")
            out.flush()

    def on_truth(_k: str, b: bytes) -> None:
        m = decode(b, SimTruth)
        write({"t": "truth", "x": m.x, "y": m.y, "stamp": m.stamp, "collisions": m.collisions})

    def on_odom(_k: str, b: bytes) -> None:
        m = decode(b, Odom)
        write({"t": "odom", "v": m.v, "w": m.w, "stamp": m.stamp})

    def on_cmd(_k: str, b: bytes) -> None:
        m = decode(b, SafeTwist)
        write({"t": "cmd", "v": m.v, "w": m.w, "reason": m.reason, "stamp": m.stamp})

    def on_status(_k: str, b: bytes) -> None:
        m = decode(b, NavStatus)
        write({"t": "nav", "state": m.state, "goal_id": m.goal_id, "distance": m.distance})

    with ZenohBus(zenoh_config(a.zenoh, connect=[a.connect])) as bus:
        bus.subscribe(keys.key(a.ns, keys.SIM_TRUTH), on_truth)
        bus.subscribe(keys.key(a.ns, keys.ODOM), on_odom)
        bus.subscribe(keys.key(a.ns, keys.CMD_SAFE), on_cmd)
        bus.subscribe(keys.key(a.ns, keys.NAV_STATUS), on_status)
        write({"t": "ready"})
        stop.wait()
    out.close()


if __name__ == "__main__":
    main()
