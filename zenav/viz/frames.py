"""The viewer's data path: the latest zenav messages -> what the viewer sends, for one tick.

:func:`frame_data` is pure (plain dicts, testable headless); :func:`to_foxglove` turns it into
Foxglove messages. Frames: ``odom`` (world) and ``base_link`` (the robot). Per tick:

- ``/scan``: LaserScan in base_link;
- ``/tf``: FrameTransform odom -> base_link;
- ``/lomap``: Grid (free 0 / occupied 100 / unknown 50) in base_link, centred on the robot;
- ``/scene``: SceneUpdate: the robot's footprint, the path so far, the sub-goal, pedestrians
  (from sim truth when present), the allowed sub-goal sectors, the last safety intervention.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from zenav.msg import LoMap, Odom, SafetyEvent, Scan, SimTruth, Subgoal
from zenav.perception.core import PerceptionConfig, sector_polar

ROBOT_HEIGHT = 0.3  # [m] drawn height of the robot
PEDESTRIAN_HEIGHT = 1.7  # [m]
PATH_POINTS = 2000  # the path so far keeps this many poses
LOMAP_VALUES = (0, 100, 50)  # free, occupied, unknown as grid intensities
COLORS = {
    "robot": (0.85, 0.2, 0.2, 0.9),
    "path": (0.9, 0.3, 0.1, 1.0),
    "subgoal": (0.1, 0.4, 0.95, 1.0),
    "pedestrian": (0.5, 0.2, 0.7, 0.7),
    "sector": (0.2, 0.8, 0.3, 0.6),
    "safety": (1.0, 0.6, 0.0, 1.0),
}


@dataclass
class ViewerState:
    """The latest message of each kind, and the path so far."""

    scan: Scan | None = None
    odom: Odom | None = None
    lomap: LoMap | None = None
    subgoal: Subgoal | None = None
    truth: SimTruth | None = None
    event: SafetyEvent | None = None
    path: deque[tuple[float, float]] = field(default_factory=lambda: deque(maxlen=PATH_POINTS))

    def update(self, msg: Any) -> None:
        if isinstance(msg, Scan):
            self.scan = msg
        elif isinstance(msg, Odom):
            self.odom = msg
            if (
                not self.path
                or math.hypot(msg.x - self.path[-1][0], msg.y - self.path[-1][1]) > 1e-3
            ):
                self.path.append((msg.x, msg.y))
        elif isinstance(msg, LoMap):
            self.lomap = msg
        elif isinstance(msg, Subgoal):
            self.subgoal = msg
        elif isinstance(msg, SimTruth):
            self.truth = msg
        elif isinstance(msg, SafetyEvent):
            self.event = msg


def frame_data(
    st: ViewerState, pcfg: PerceptionConfig, robot_radius: float
) -> dict[str, dict[str, Any]]:
    """What one tick sends, by topic, as plain data (empty parts are left out)."""
    out: dict[str, dict[str, Any]] = {}
    t = st.odom.stamp if st.odom else (st.scan.stamp if st.scan else 0.0)
    if st.odom is not None:
        o = st.odom
        out["/tf"] = {
            "stamp": t,
            "parent": "odom",
            "child": "base_link",
            "xyz": (o.x, o.y, 0.0),
            "yaw": o.yaw,
        }
    if st.scan is not None:
        s = st.scan
        r = np.where(np.isfinite(s.ranges), s.ranges, 0.0).astype(float)
        out["/scan"] = {
            "stamp": t,
            "frame": "base_link",
            "start_angle": s.angle_min,
            "end_angle": s.angle_min + s.angle_increment * (len(r) - 1),
            "ranges": r.tolist(),
        }
    if st.lomap is not None:
        g = st.lomap.grids[0]
        n = g.shape[0]
        res = st.lomap.resolution
        # Grid rows run along its y axis: our row i is the robot's x, column j its y -> transpose
        data = np.ascontiguousarray(np.asarray(LOMAP_VALUES, np.uint8)[g].T).tobytes()
        out["/lomap"] = {
            "stamp": t,
            "frame": "base_link",
            "origin": (-n * res / 2, -n * res / 2),
            "cells": n,
            "cell_size": res,
            "data": data,
        }
    ents: list[dict[str, Any]] = []
    if st.odom is not None:
        o = st.odom
        ents.append(
            {
                "id": "robot",
                "frame": "odom",
                "cylinders": [
                    (
                        (o.x, o.y, ROBOT_HEIGHT / 2),
                        (2 * robot_radius, 2 * robot_radius, ROBOT_HEIGHT),
                        COLORS["robot"],
                    )
                ],
            }
        )
    if len(st.path) > 1:
        ents.append(
            {
                "id": "path",
                "frame": "odom",
                "line": ([(x, y, 0.02) for x, y in st.path], COLORS["path"]),
            }
        )
    if st.subgoal is not None and st.subgoal.active:
        ents.append(
            {
                "id": "subgoal",
                "frame": "odom",
                "spheres": [((st.subgoal.x, st.subgoal.y, 0.1), 0.25, COLORS["subgoal"])],
            }
        )
    if st.truth is not None and len(st.truth.pedestrians):
        ents.append(
            {
                "id": "pedestrians",
                "frame": "odom",
                "cylinders": [
                    (
                        (float(p[0]), float(p[1]), PEDESTRIAN_HEIGHT / 2),
                        (0.5, 0.5, PEDESTRIAN_HEIGHT),
                        COLORS["pedestrian"],
                    )
                    for p in st.truth.pedestrians
                ],
            }
        )
    if st.lomap is not None:
        pol = sector_polar(pcfg)[st.lomap.mask]
        ents.append(
            {
                "id": "sector_mask",
                "frame": "base_link",
                "spheres": [
                    ((float(d * math.cos(a)), float(d * math.sin(a)), 0.05), 0.1, COLORS["sector"])
                    for d, a in pol
                ],
            }
        )
    if st.event is not None:
        e = st.event
        ents.append(
            {
                "id": "safety",
                "frame": "base_link",
                "text": (f"safety #{e.count}: {e.kind} x{e.factor:.2f}", COLORS["safety"]),
            }
        )
    if ents:
        out["/scene"] = {"stamp": t, "entities": ents}
    return out


def to_foxglove(frame: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Foxglove messages (foxglove-sdk) for the plain frame of :func:`frame_data`."""
    from foxglove import messages as fm

    def ts(t: float) -> Any:
        return fm.Timestamp(int(t), int((t - int(t)) * 1e9))

    def q(yaw: float) -> Any:
        return fm.Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))

    def pose(xyz: tuple[float, float, float], yaw: float = 0.0) -> Any:
        return fm.Pose(position=fm.Vector3(x=xyz[0], y=xyz[1], z=xyz[2]), orientation=q(yaw))

    def color(c: tuple[float, float, float, float]) -> Any:
        return fm.Color(r=c[0], g=c[1], b=c[2], a=c[3])

    out: dict[str, Any] = {}
    if "/tf" in frame:
        f = frame["/tf"]
        out["/tf"] = fm.FrameTransform(
            timestamp=ts(f["stamp"]),
            parent_frame_id=f["parent"],
            child_frame_id=f["child"],
            translation=fm.Vector3(x=f["xyz"][0], y=f["xyz"][1], z=f["xyz"][2]),
            rotation=q(f["yaw"]),
        )
    if "/scan" in frame:
        f = frame["/scan"]
        out["/scan"] = fm.LaserScan(
            timestamp=ts(f["stamp"]),
            frame_id=f["frame"],
            pose=pose((0.0, 0.0, 0.0)),
            start_angle=f["start_angle"],
            end_angle=f["end_angle"],
            ranges=f["ranges"],
        )
    if "/lomap" in frame:
        f = frame["/lomap"]
        field_ = fm.PackedElementField(
            name="occupancy", offset=0, type=fm.PackedElementFieldNumericType.Uint8
        )
        out["/lomap"] = fm.Grid(
            timestamp=ts(f["stamp"]),
            frame_id=f["frame"],
            pose=pose((f["origin"][0], f["origin"][1], 0.0)),
            column_count=f["cells"],
            cell_size=fm.Vector2(x=f["cell_size"], y=f["cell_size"]),
            row_stride=f["cells"],
            cell_stride=1,
            fields=[field_],
            data=f["data"],
        )
    if "/scene" in frame:
        f = frame["/scene"]
        ents = []
        for e in f["entities"]:
            kw: dict[str, Any] = {}
            if "cylinders" in e:
                kw["cylinders"] = [
                    fm.CylinderPrimitive(
                        pose=pose(p),
                        size=fm.Vector3(x=s[0], y=s[1], z=s[2]),
                        bottom_scale=1.0,
                        top_scale=1.0,
                        color=color(c),
                    )
                    for p, s, c in e["cylinders"]
                ]
            if "spheres" in e:
                kw["spheres"] = [
                    fm.SpherePrimitive(pose=pose(p), size=fm.Vector3(x=d, y=d, z=d), color=color(c))
                    for p, d, c in e["spheres"]
                ]
            if "line" in e:
                pts, c = e["line"]
                kw["lines"] = [
                    fm.LinePrimitive(
                        type=fm.LinePrimitiveLineType.LineStrip,
                        thickness=0.05,
                        points=[fm.Point3(x=x, y=y, z=z) for x, y, z in pts],
                        color=color(c),
                    )
                ]
            if "text" in e:
                text, c = e["text"]
                kw["texts"] = [
                    fm.TextPrimitive(
                        pose=pose((0.0, 0.0, 0.8)),
                        billboard=True,
                        font_size=14.0,
                        scale_invariant=True,
                        color=color(c),
                        text=text,
                    )
                ]
            ents.append(
                fm.SceneEntity(timestamp=ts(f["stamp"]), frame_id=e["frame"], id=e["id"], **kw)
            )
        out["/scene"] = fm.SceneUpdate(entities=ents)
    return out
