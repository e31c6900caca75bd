"""ROS 2 over Zenoh without ROS: key names and CDR payloads for a robot's scan, odom and cmd_vel.

Two ways a ROS 2 robot shows up on Zenoh, both handled:

- ``bridge``: zenoh-bridge-ros2dds publishes each DDS topic under its plain name
  (``[<namespace>/]scan``), the payload the topic's CDR bytes.
- ``rmw_zenoh``: ROS 2 nodes running rmw_zenoh name a topic
  ``<domain>/[<namespace>/]<topic>/<pkg>::msg::dds_::<Type>_/<RIHS01 type hash>``; the payload is
  the same CDR, and publishers attach (sequence number, source timestamp, 16-byte GID).

CDR encoding and the type hashes come from ``rosbags`` (its built-in ROS 2 message store), so no
ROS installation is needed. Everything here is pure: the driver service does the I/O.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any, Literal

import numpy as np

from zenav.errors import DecodeError
from zenav.msg import Odom, Scan

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"


@cache
def typestore(distro: str = "humble") -> Any:
    """The rosbags message store of a ROS 2 distribution (humble, jazzy, ...)."""
    from rosbags.typesys import Stores, get_typestore

    try:
        store = Stores[f"ROS2_{distro.upper()}"]
    except KeyError:
        known = ", ".join(s.name[5:].lower() for s in Stores if s.name.startswith("ROS2_"))
        raise ValueError(f"unknown ROS 2 distribution {distro!r} (known: {known})") from None
    return get_typestore(store)


def dds_type_name(typename: str) -> str:
    """``sensor_msgs/msg/LaserScan`` -> ``sensor_msgs::msg::dds_::LaserScan_`` (rmw_zenoh)."""
    pkg, kind, name = typename.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def ros_key(
    mode: Literal["bridge", "rmw_zenoh"],
    topic: str,
    typename: str,
    domain_id: int = 0,
    namespace: str = "",
    distro: str = "humble",
) -> str:
    """The Zenoh key a ROS 2 topic travels on."""
    name = "/".join(p for p in (namespace.strip("/"), topic.strip("/")) if p)
    if mode == "bridge":
        return name
    if mode == "rmw_zenoh":
        h = typestore(distro).hash_rihs01(typename)
        return f"{domain_id}/{name}/{dds_type_name(typename)}/{h}"
    raise ValueError(f"mode must be bridge or rmw_zenoh, not {mode!r}")


def _stamp(header: Any) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def _deserialize(raw: bytes, typename: str, distro: str) -> Any:
    try:
        return typestore(distro).deserialize_cdr(raw, typename)
    except Exception as e:  # rosbags raises several kinds on short or garbled bytes
        raise DecodeError("", f"not a CDR {typename}: {type(e).__name__}: {e}", typename) from e


def scan_from_cdr(raw: bytes, seq: int, distro: str = "humble") -> Scan:
    """A CDR LaserScan as a zenav Scan. Returns outside [range_min, range_max] become ``inf``
    (no return: the LDS reports 0 there); NaN stays NaN (invalid beam)."""
    m = _deserialize(raw, LASER_SCAN, distro)
    if not m.angle_increment > 0 or not math.isfinite(m.angle_increment):
        raise DecodeError("angle_increment", f"must be > 0, got {m.angle_increment}", LASER_SCAN)
    r = np.asarray(m.ranges, np.float32).copy()
    with np.errstate(invalid="ignore"):
        out = (r < m.range_min) | (r > m.range_max)
    r[out & ~np.isnan(r)] = np.inf
    return Scan(
        ranges=r,
        angle_min=float(math.remainder(m.angle_min, 2 * math.pi)),
        angle_increment=float(m.angle_increment),
        range_min=float(m.range_min),
        range_max=float(m.range_max),
        stamp=_stamp(m.header),
        seq=seq,
    )


def odom_from_cdr(raw: bytes, seq: int, distro: str = "humble") -> Odom:
    """A CDR Odometry as a zenav Odom (planar: yaw from the quaternion, forward speed, yaw
    rate). A non-finite pose or twist is refused."""
    m = _deserialize(raw, ODOMETRY, distro)
    p, q = m.pose.pose.position, m.pose.pose.orientation
    t = m.twist.twist
    vals = (p.x, p.y, q.x, q.y, q.z, q.w, t.linear.x, t.angular.z)
    if not all(math.isfinite(v) for v in vals):
        raise DecodeError("pose", f"non-finite odometry {vals}", ODOMETRY)
    yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    return Odom(
        x=float(p.x),
        y=float(p.y),
        yaw=yaw,
        v=float(t.linear.x),
        w=float(t.angular.z),
        stamp=_stamp(m.header),
        seq=seq,
    )


def twist_to_cdr(v: float, w: float, distro: str = "humble") -> bytes:
    """A planar command as CDR ``geometry_msgs/msg/Twist`` bytes."""
    ts = typestore(distro)
    vec = ts.types["geometry_msgs/msg/Vector3"]
    msg = ts.types[TWIST](
        linear=vec(x=float(v), y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=float(w))
    )
    return bytes(ts.serialize_cdr(msg, TWIST))


def twist_from_cdr(raw: bytes, distro: str = "humble") -> tuple[float, float]:
    m = _deserialize(raw, TWIST, distro)
    return float(m.linear.x), float(m.angular.z)


def rmw_attachment(seq: int, stamp_ns: int, gid: bytes) -> bytes:
    """rmw_zenoh's publisher attachment: int64 sequence number, int64 source timestamp [ns],
    16-byte GID, in Zenoh's own serialization (little-endian, the GID a fixed-size array)."""
    from zenoh.ext import Int64, UInt8, z_serialize

    if len(gid) != 16:
        raise ValueError(f"a GID has 16 bytes, not {len(gid)}")
    return bytes(
        z_serialize((Int64(seq), Int64(stamp_ns), tuple(UInt8(b) for b in gid))).to_bytes()
    )
