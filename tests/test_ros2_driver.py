"""TurtleBot3 driver: ROS 2 key names, CDR payloads made by rosbags, and the service between a
peer that plays the robot (zenoh-bridge-ros2dds or rmw_zenoh naming) and the zenav graph."""

from __future__ import annotations

import math
import queue
import time

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from zenav import keys
from zenav.bus.zenoh_bus import ZenohBus
from zenav.config import ROOT
from zenav.errors import DecodeError
from zenav.msg import Odom, SafeTwist, Scan, encode
from zenav.ros2 import (
    LASER_SCAN,
    ODOMETRY,
    TWIST,
    odom_from_cdr,
    rmw_attachment,
    ros_key,
    scan_from_cdr,
    twist_from_cdr,
    twist_to_cdr,
)
from zenav.sim.robot import load_robot
from zenav.testing import Inbox, client_config_as

TS = get_typestore(Stores.ROS2_HUMBLE)
BURGER = load_robot("turtlebot3_burger")


def _header(t: float) -> object:
    H, T = TS.types["std_msgs/msg/Header"], TS.types["builtin_interfaces/msg/Time"]
    return H(stamp=T(sec=int(t), nanosec=int(round((t % 1) * 1e9))), frame_id="base_scan")


def lds_scan_cdr(t: float, ranges: np.ndarray) -> bytes:
    """An LDS-01-like scan: 360 beams from 0 rad, 0 where there is no return."""
    M = TS.types[LASER_SCAN]
    n = len(ranges)
    msg = M(
        header=_header(t),
        angle_min=0.0,
        angle_max=float(2 * math.pi * (n - 1) / n),
        angle_increment=float(2 * math.pi / n),
        time_increment=0.0,
        scan_time=0.2,
        range_min=0.12,
        range_max=3.5,
        ranges=np.asarray(ranges, np.float32),
        intensities=np.zeros(n, np.float32),
    )
    return bytes(TS.serialize_cdr(msg, LASER_SCAN))


def odom_cdr(t: float, x: float, y: float, yaw: float, v: float, w: float) -> bytes:
    ty = TS.types
    P, Q = ty["geometry_msgs/msg/Point"], ty["geometry_msgs/msg/Quaternion"]
    V = ty["geometry_msgs/msg/Vector3"]
    msg = ty[ODOMETRY](
        header=_header(t),
        child_frame_id="base_footprint",
        pose=ty["geometry_msgs/msg/PoseWithCovariance"](
            pose=ty["geometry_msgs/msg/Pose"](
                position=P(x=x, y=y, z=0.0),
                orientation=Q(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)),
            ),
            covariance=np.zeros(36),
        ),
        twist=ty["geometry_msgs/msg/TwistWithCovariance"](
            twist=ty[TWIST](linear=V(x=v, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=w)),
            covariance=np.zeros(36),
        ),
    )
    return bytes(TS.serialize_cdr(msg, ODOMETRY))


# -- pure --------------------------------------------------------------------------------


def test_keys_follow_bridge_and_rmw_zenoh_naming() -> None:
    assert ros_key("bridge", "scan", LASER_SCAN) == "scan"
    assert ros_key("bridge", "cmd_vel", TWIST, namespace="/tb3_0/") == "tb3_0/cmd_vel"
    k = ros_key("rmw_zenoh", "cmd_vel", TWIST, domain_id=7, namespace="tb3_0")
    assert k == ("7/tb3_0/cmd_vel/geometry_msgs::msg::dds_::Twist_/" + TS.hash_rihs01(TWIST))
    assert TS.hash_rihs01(TWIST).startswith("RIHS01_")
    with pytest.raises(ValueError, match="mode"):
        ros_key("dds", "scan", LASER_SCAN)  # type: ignore[arg-type]


def test_lds_scan_converts_no_return_to_inf_and_keeps_nan() -> None:
    r = np.full(360, 2.0, np.float32)
    r[10], r[20], r[30] = 0.0, np.nan, 9.0
    s = scan_from_cdr(lds_scan_cdr(12.5, r), seq=3)
    assert s.seq == 3 and s.stamp == pytest.approx(12.5)
    assert len(s.ranges) == 360 and s.angle_increment == pytest.approx(math.radians(1))
    assert np.isinf(s.ranges[10]) and np.isnan(s.ranges[20]) and np.isinf(s.ranges[30])
    assert s.ranges[0] == pytest.approx(2.0)
    encode(s)  # a valid zenav Scan


def test_odom_yaw_from_quaternion_and_garbage_refused() -> None:
    o = odom_from_cdr(odom_cdr(3.25, 1.0, -2.0, 2.5, 0.1, -0.4), seq=1)
    assert (o.x, o.y, o.v, o.w) == pytest.approx((1.0, -2.0, 0.1, -0.4))
    assert o.yaw == pytest.approx(2.5) and o.stamp == pytest.approx(3.25)
    with pytest.raises(DecodeError, match="not a CDR"):
        odom_from_cdr(b"\x00\x01\x00\x00garbage", seq=1)
    with pytest.raises(DecodeError, match="non-finite"):
        odom_from_cdr(odom_cdr(0.0, math.nan, 0.0, 0.0, 0.0, 0.0), seq=1)


def test_twist_bytes_are_rosbags_cdr_and_profile_keeps_curvature() -> None:
    b = twist_to_cdr(0.2, -1.0)
    m = TS.deserialize_cdr(b, TWIST)
    assert (m.linear.x, m.angular.z) == pytest.approx((0.2, -1.0))
    v, w = BURGER.clamp(0.5, 1.0)
    assert v == pytest.approx(BURGER.v_max) and w / v == pytest.approx(2.0)
    assert BURGER.clamp(0.0, -9.0) == pytest.approx((0.0, -BURGER.w_max))
    assert BURGER.clamp(-1.0, 0.0) == pytest.approx((BURGER.v_min, 0.0))
    assert BURGER.clamp(math.nan, 0.3) == (0.0, 0.0)
    att = rmw_attachment(5, 1_000, bytes(range(16)))
    assert len(att) == 32 and att[:8] == (5).to_bytes(8, "little")


# -- the service between a ROS 2 peer and the graph ----------------------------------------


@pytest.mark.parametrize("mode", ["bridge", "rmw_zenoh"])
def test_driver_between_ros2_peer_and_graph(mode: str, zbus: ZenohBus, start_service) -> None:  # type: ignore[no-untyped-def]
    ns = "tb3_0"
    start_service(
        "turtlebot3",
        sets=[f"mode={mode}", f"ros_namespace={ns}", "domain_id=3", "cmd_timeout_s=0.3"],
    )
    cmd_key = ros_key(mode, "cmd_vel", TWIST, 3, ns)  # type: ignore[arg-type]
    got: queue.Queue[tuple[bytes, bytes | None]] = queue.Queue()

    def on_cmd(s: object) -> None:
        att = s.attachment.to_bytes() if s.attachment is not None else None  # type: ignore[attr-defined]
        got.put((s.payload.to_bytes(), att))  # type: ignore[attr-defined]

    sub = zbus.session.declare_subscriber(cmd_key, on_cmd)
    scans = Inbox(zbus, keys.key(keys.DEFAULT_NS, keys.SCAN), Scan)
    odoms = Inbox(zbus, keys.key(keys.DEFAULT_NS, keys.ODOM), Odom)
    time.sleep(0.5)
    ranges = np.full(360, 1.5, np.float32)
    ranges[90] = 0.0
    for k in range(3):
        zbus.put(
            ros_key(mode, "odom", ODOMETRY, 3, ns), odom_cdr(100.0 + k, 1.0, 2.0, 0.3, 0.1, 0.0)
        )  # type: ignore[arg-type]
        time.sleep(0.1)
        zbus.put(ros_key(mode, "scan", LASER_SCAN, 3, ns), lds_scan_cdr(100.05 + k, ranges))  # type: ignore[arg-type]
        time.sleep(0.1)
    s, o = scans.get(), odoms.get()
    assert s.seq == o.seq >= 1, "scan and odometry of a tick share one seq"
    assert len(s.ranges) == 360 and np.isinf(s.ranges[90])
    assert (o.x, o.y, o.yaw) == pytest.approx((1.0, 2.0, 0.3))

    # a safe command above the Burger's limits comes back clamped, as CDR Twist
    zbus.put(
        keys.key(keys.DEFAULT_NS, keys.CMD_SAFE),
        encode(SafeTwist(v=0.5, w=0.5, factor=1.0, stamp=100.0, seq=1)),
    )
    payload, att = got.get(timeout=10)
    v, w = twist_from_cdr(payload)
    assert v == pytest.approx(BURGER.v_max) and w == pytest.approx(BURGER.v_max)
    if mode == "rmw_zenoh":
        assert att is not None and len(att) == 32
    # no more commands: the driver stops the robot itself
    payload, _ = got.get(timeout=5)
    assert twist_from_cdr(payload) == (0.0, 0.0)
    sub.undeclare()


def test_turtlebot3_half_drives_a_ros2_robot_through_safety(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """launch/turtlebot3.yaml as shipped (router, ACL, driver, safety) against a peer playing
    the robot's ROS 2 side: its CDR scans and odometry reach the graph, the laptop's controller
    command comes back as CDR cmd_vel, within the Burger's limits."""
    from zenav.bus.zenoh_bus import CERTS_ENV, zenoh_config
    from zenav.certs import CertsConfig, make_certs
    from zenav.launch.graph import load_graph
    from zenav.launch.runner import Launcher, free_port
    from zenav.msg import Twist

    make_certs(CertsConfig(identities=["robot", "laptop"]), tmp_path / "certs")
    monkeypatch.setenv(CERTS_ENV, str(tmp_path / "certs"))
    ros_ep = f"tcp/127.0.0.1:{free_port()}"
    ros = ZenohBus(zenoh_config("config/zenoh/local.json5", listen=[ros_ep]))
    got: queue.Queue[bytes] = queue.Queue()
    sub = ros.session.declare_subscriber("cmd_vel", lambda s: got.put(s.payload.to_bytes()))
    laptop_ep = f"tls/localhost:{free_port()}"
    graph = load_graph(ROOT / "launch/turtlebot3.yaml")
    with Launcher(graph, log_dir=tmp_path, console=None, connect=[ros_ep], listen=[laptop_ep]) as L:
        L.wait_ready()
        laptop = ZenohBus(zenoh_config(client_config_as("laptop", tmp_path), connect=[laptop_ep]))
        odoms = Inbox(laptop, keys.key("tb3", keys.ODOM), Odom)
        ranges = np.full(360, 3.0, np.float32)
        deadline = time.monotonic() + 30
        v = 0.0
        t = 50.0
        while time.monotonic() < deadline and v <= 0.0:
            ros.put("odom", odom_cdr(t, 0.0, 0.0, 0.0, 0.0, 0.0))
            ros.put("scan", lds_scan_cdr(t + 0.01, ranges))
            t += 0.2
            try:
                o = odoms.get(timeout=0.3)
                laptop.put(
                    keys.key("tb3", keys.CMD_RAW),
                    encode(Twist(v=0.4, w=0.0, stamp=o.stamp, seq=o.seq)),
                )
            except TimeoutError:
                continue
            while not got.empty():
                v = max(v, twist_from_cdr(got.get())[0])
        assert v == pytest.approx(BURGER.v_max), "no clamped cmd_vel reached the ROS side"
        laptop.close()
    sub.undeclare()
    ros.close()
