"""Robot/laptop split: the robot's router refuses strangers (TLS with client certificates plus
an access-control list), and across a real link (two network namespaces joined by a veth pair)
the robot stops by itself when the link is cut and reaches its goal once the link returns."""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import pytest
import zenoh

from zenav import keys
from zenav.bus.zenoh_bus import CERTS_ENV, ZenohBus, zenoh_config
from zenav.certs import CertsConfig, make_certs
from zenav.config import ROOT, read_yaml
from zenav.errors import ConfigError
from zenav.launch.graph import load_graph
from zenav.launch.runner import Launcher, free_port
from zenav.msg import Odom, SafeTwist, Twist, decode, encode
from zenav.testing import client_config_as

ROBOT_IP, LAPTOP_IP = "10.77.0.1", "10.77.0.2"
NS = "tb3"


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Our CA with robot, laptop and a third identity; a stranger's CA issuing 'laptop'."""
    ours = tmp_path_factory.mktemp("certs")
    make_certs(
        CertsConfig(identities=["robot", "laptop", "viewer"], hosts=["localhost", ROBOT_IP]),
        ours,
    )
    theirs = tmp_path_factory.mktemp("stranger")
    make_certs(CertsConfig(identities=["laptop"], hosts=["localhost"]), theirs)
    return {"ours": ours, "theirs": theirs}


def _session(
    zcfg: str, endpoint: str, certs_dir: Path, monkeypatch: pytest.MonkeyPatch
) -> ZenohBus:
    monkeypatch.setenv(CERTS_ENV, str(certs_dir))
    return ZenohBus(zenoh_config(zcfg, connect=[endpoint]))


def test_tls_files_missing_is_a_clear_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(CERTS_ENV, str(tmp_path))
    with pytest.raises(ConfigError, match="zenav certs"):
        zenoh_config("config/zenoh/robot.json5")


def test_certs_are_private_and_chain_to_the_ca(certs: dict[str, Path]) -> None:
    from cryptography import x509

    d = certs["ours"]
    for name in ("ca", "robot", "laptop"):
        assert (d / f"{name}.key").stat().st_mode & 0o077 == 0
    ca = x509.load_pem_x509_certificate((d / "ca.pem").read_bytes())
    robot = x509.load_pem_x509_certificate((d / "robot.pem").read_bytes())
    robot.verify_directly_issued_by(ca)
    san = robot.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert "localhost" in san.get_values_for_type(x509.DNSName)
    with pytest.raises(FileExistsError):
        make_certs(CertsConfig(identities=["robot"]), d)


def test_auth_robot_refuses_strangers_and_takes_the_laptops_commands(
    certs: dict[str, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Plain TCP and a stranger's certificate get no session; a known certificate with no
    rights and the laptop's attempt at the wheels' topic are dropped by the access-control
    list (the sim never moves); the laptop's controller commands drive the robot."""
    monkeypatch.setenv(CERTS_ENV, str(certs["ours"]))
    graph = load_graph(ROOT / "launch/robot.yaml")
    port = free_port()
    outside = f"tls/localhost:{port}"
    with Launcher(
        graph,
        log_dir=tmp_path,
        console=None,
        listen=[outside],
        extra_args={"sim": ["--set", "backend=fast"]},
    ) as launcher:
        launcher.wait_ready()
        robot = _session("config/zenoh/robot_node.json5", outside, certs["ours"], monkeypatch)
        odoms: list[Odom] = []
        robot.subscribe(keys.key(NS, keys.ODOM), lambda _k, b: odoms.append(decode(b, Odom)))
        safe: list[SafeTwist] = []
        robot.subscribe(
            keys.key(NS, keys.CMD_SAFE), lambda _k, b: safe.append(decode(b, SafeTwist))
        )

        # no session at all: plain TCP on the TLS port, a certificate from another CA
        with pytest.raises(zenoh.ZError):
            _session(
                "config/zenoh/laptop_node.json5",
                f"tcp/localhost:{port}",
                certs["ours"],
                monkeypatch,
            )
        with pytest.raises(zenoh.ZError):
            _session(client_config_as("laptop", tmp_path), outside, certs["theirs"], monkeypatch)

        def drive(bus: ZenohBus, topic: str, v: float, until: float) -> None:
            while time.monotonic() < until:
                if odoms:
                    o = odoms[-1]
                    bus.put(
                        keys.key(NS, topic), encode(Twist(v=v, w=0.0, stamp=o.stamp, seq=o.seq))
                    )
                time.sleep(0.05)

        def wait_odom(n: int) -> None:
            deadline = time.monotonic() + 30.0
            while len(odoms) < n and time.monotonic() < deadline:
                time.sleep(0.05)
            assert len(odoms) >= n, "no odometry from the robot"

        wait_odom(5)
        # a certificate of our CA that the access-control list does not name, and the laptop
        viewer = _session(client_config_as("viewer", tmp_path), outside, certs["ours"], monkeypatch)
        laptop = _session(client_config_as("laptop", tmp_path), outside, certs["ours"], monkeypatch)
        mark = len(odoms)
        for bus, topic in (
            (viewer, keys.CMD_RAW),
            (viewer, keys.CMD_SAFE),
            (laptop, keys.CMD_SAFE),
        ):
            drive(bus, topic, 0.3, time.monotonic() + 1.0)
        wait_odom(mark + 20)
        assert all(abs(o.v) < 1e-6 for o in odoms[mark:]), "a refused command moved the robot"
        assert all(abs(c.v) < 1e-6 for c in safe), "a refused command reached cmd/safe"

        # the laptop's controller output goes through the robot's safety filter to the wheels
        mark = len(odoms)
        drive(laptop, keys.CMD_RAW, 0.15, time.monotonic() + 2.0)
        moving = [o.v for o in odoms[mark:] if o.v > 0.05]
        assert moving, "the laptop's commands did not reach the robot"
        for b in (viewer, laptop, robot):
            b.close()


# -- across a real link --------------------------------------------------------------------


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, text=True)


@pytest.fixture
def link() -> Iterator[dict[str, str]]:
    """Two network namespaces, robot and laptop, joined by a veth pair."""
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("network namespaces need root and iproute2 (`ip`)")
    tag = uuid.uuid4().hex[:6]
    n = {"robot": f"zr{tag}", "laptop": f"zl{tag}", "vr": f"vr{tag}", "vl": f"vl{tag}"}
    try:
        _ip("netns", "add", n["robot"])
        _ip("netns", "add", n["laptop"])
    except subprocess.CalledProcessError as e:
        for ns in (n["robot"], n["laptop"]):
            with contextlib.suppress(subprocess.CalledProcessError):
                _ip("netns", "del", ns)
        pytest.skip(f"cannot make network namespaces here: {e.stderr.strip()}")
    try:
        _ip("link", "add", n["vr"], "type", "veth", "peer", "name", n["vl"])
        _ip("link", "set", n["vr"], "netns", n["robot"])
        _ip("link", "set", n["vl"], "netns", n["laptop"])
        _ip("-n", n["robot"], "addr", "add", f"{ROBOT_IP}/24", "dev", n["vr"])
        _ip("-n", n["laptop"], "addr", "add", f"{LAPTOP_IP}/24", "dev", n["vl"])
        for ns, dev in ((n["robot"], n["vr"]), (n["laptop"], n["vl"])):
            _ip("-n", ns, "link", "set", "lo", "up")
            _ip("-n", ns, "link", "set", dev, "up")
        yield n
    finally:
        for ns in (n["robot"], n["laptop"]):
            with contextlib.suppress(subprocess.CalledProcessError):
                _ip("netns", "del", ns)


class _Procs:
    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[bytes]] = []
        self.logs: list[IO[bytes]] = []

    def start(
        self, netns: str, args: list[str], log: Path, env: dict[str, str]
    ) -> subprocess.Popen[bytes]:
        f = log.open("wb")
        self.logs.append(f)
        p = subprocess.Popen(
            ["ip", "netns", "exec", netns, *args],
            cwd=ROOT,
            env=env,
            stdout=f,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        self.procs.append(p)
        return p

    def stop(self) -> None:
        for p in reversed(self.procs):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(self.procs):
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
        for f in self.logs:
            f.close()


def _records(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        with contextlib.suppress(json.JSONDecodeError):  # a line being written
            out.append(json.loads(line))
    return out


def _wait(path: Path, pred, timeout: float, what: str, logs: Path):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = pred(_records(path))
        if got:
            return got
        time.sleep(0.2)
    tails = "\n".join(
        f"--- {f.name}\n" + "\n".join(f.read_text(errors="replace").splitlines()[-15:])
        for f in sorted([*logs.rglob("*.log"), *logs.glob("*.out")])
    )
    raise AssertionError(f"timed out waiting for {what}\n{tails}")


def _wait_text(path: Path, text: str, timeout: float, logs: Path) -> None:
    _wait(
        path,
        lambda _r: path.exists() and text in path.read_text(errors="replace"),
        timeout,
        f"{text!r} in {path.name}",
        logs,
    )


def test_split_netns_link_loss_deadman_and_resume(
    link: dict[str, str], certs: dict[str, Path], tmp_path: Path
) -> None:
    """home1 across a veth link: cut mid-run, the robot-side safety stops the robot within the
    dead-man time and says why; restored, the same processes carry on to the goal."""
    deadman = float(read_yaml(ROOT / "config/services/safety.yaml")["cmd_timeout_s"])
    # [s] wall, beyond the dead-man time: its timer's poll period and scheduling on a busy
    # machine for the stop command; the same plus braking to rest for the robot
    cmd_slack, rest_slack = 0.5, 1.5
    env = {**os.environ, CERTS_ENV: str(certs["ours"]), "PYTHONUNBUFFERED": "1"}
    zenav = [sys.executable, "-m", "zenav.cli"]
    probe_file = tmp_path / "probe.jsonl"
    procs = _Procs()
    try:
        procs.start(
            link["robot"],
            [*zenav, "launch", "launch/robot.yaml", "--log-dir", str(tmp_path / "robot")],
            tmp_path / "robot.out",
            env,
        )
        procs.start(
            link["laptop"],
            [
                *zenav,
                "launch",
                "launch/laptop.yaml",
                "--connect",
                f"tls/{ROBOT_IP}:7447",
                "--log-dir",
                str(tmp_path / "laptop"),
            ],
            tmp_path / "laptop.out",
            env,
        )
        for half in ("robot", "laptop"):
            _wait_text(tmp_path / f"{half}.out", "all services up", 180, tmp_path)
        procs.start(
            link["robot"],
            [
                sys.executable,
                str(ROOT / "tests/split_probe.py"),
                "--zenoh",
                "config/zenoh/robot_node.json5",
                "--connect",
                "tls/localhost:7447",
                "--out",
                str(probe_file),
            ],
            tmp_path / "probe.out",
            env,
        )
        procs.start(
            link["laptop"],
            [
                *zenav,
                "goal",
                "--from-sim",
                "--wait",
                "--timeout",
                "400",
                "--json",
                str(tmp_path / "goal.json"),
            ],
            tmp_path / "goal.out",
            env,
        )

        def truths(r: list[dict]) -> list[dict]:
            return [x for x in r if x["t"] == "truth"]

        def moved(r):
            tr = truths(r)
            if len(tr) < 2:
                return None
            d = math.hypot(tr[-1]["x"] - tr[0]["x"], tr[-1]["y"] - tr[0]["y"])
            odo = [x for x in r if x["t"] == "odom"]
            return d > 1.0 and odo and odo[-1]["v"] > 0.05

        _wait(probe_file, moved, 240, "the robot to drive across the link", tmp_path)

        # cut the link on the robot's side
        _ip("-n", link["robot"], "link", "set", link["vr"], "down")
        t_cut = time.monotonic()

        def stopped(r):
            stops = [x for x in r if x["t"] == "odom" and x["wall"] > t_cut and abs(x["v"]) < 1e-6]
            return stops[0] if len(stops) >= 20 else None  # and stays stopped (2 s of ticks)

        first_stop = _wait(probe_file, stopped, 30, "the robot to stop after the cut", tmp_path)
        rec = _records(probe_file)
        why = [x for x in rec if x["t"] == "cmd" and x["wall"] > t_cut and x["reason"]]
        assert why and "no command" in str(why[0]["reason"]), f"no dead-man reason: {why[:3]}"
        cmd_after = float(why[0]["wall"]) - t_cut
        stop_after = float(first_stop["wall"]) - t_cut
        print(
            f"dead-man stop sent {cmd_after:.2f} s and robot at rest {stop_after:.2f} s after the"
            f" cut (dead-man {deadman} s)"
        )
        assert cmd_after <= deadman + cmd_slack
        assert stop_after <= deadman + rest_slack
        assert all(
            abs(x["v"]) < 1e-6 for x in rec if x["t"] == "odom" and x["wall"] > first_stop["wall"]
        ), "the robot moved while the link was down"

        _ip("-n", link["robot"], "link", "set", link["vr"], "up")
        t_up = time.monotonic()

        def reached(r):
            return [
                x for x in r if x["t"] == "nav" and x["wall"] > t_up and x["state"] == "reached"
            ]

        _wait(probe_file, reached, 300, "the goal after the link returned", tmp_path)
        rec = _records(probe_file)
        assert [x for x in rec if x["t"] == "odom" and x["wall"] > t_up and x["v"] > 0.05]
        # no process was restarted on either side
        for log in (tmp_path / "robot").glob("*.log"):
            assert "(restart 1)" not in log.read_text(), f"{log.name} restarted"
        for log in (tmp_path / "laptop").glob("*.log"):
            assert "(restart 1)" not in log.read_text(), f"{log.name} restarted"
    finally:
        procs.stop()
