"""Simulator service: a World (PyBullet or fast backend) on the bus.

Publishes ``scan``, ``odom``, ``clock`` and ``sim/truth`` each tick; takes commands on
``cmd/safe`` (or the configured topic); answers episode control on ``sim/episode``.

Lockstep mode: after publishing tick k it steps only when the command with seq k arrives, or
after ``lockstep_timeout_s`` of wall time (then it steps with a stop command and counts a
timeout). Real-time mode: it steps every ``dt`` of wall time with the latest command, and
stops the robot when no command arrived for ``cmd_timeout_s``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

from zenav import keys
from zenav.msg import (
    Clock,
    EpisodeReply,
    EpisodeRequest,
    Odom,
    SafeTwist,
    Scan,
    SimTruth,
    Twist,
)
from zenav.node import In, Out, Service, main
from zenav.sim.world import World, load_sim_config, make_world, with_lidar_noise
from zenav.worlds.scenario import load_scenario


@dataclass(frozen=True)
class SimServiceConfig:
    """backend: "pybullet" or "fast". scenario: shipped name or file. sim: SimConfig file.
    mode: "lockstep" or "realtime". speedup: real-time factor (realtime mode).
    lockstep_timeout_s: wall time to wait for command k [s]. cmd_timeout_s: realtime mode stops
    the robot when the last command is older than this (wall) [s].
    cmd_topic / cmd_msg: where commands come from and their type ("safe_twist" from the safety
    filter, "twist" straight from a controller). autostart: start an episode (seed, task) at
    start-up. poll_s: how often the loop checks timers [s]. lidar_noise_std: overrides the sim
    file's range noise [m] when set (``zenav eval --lidar-noise``)."""

    backend: Literal["pybullet", "fast"] = "pybullet"
    scenario: str = "home1"
    sim: str = "config/sim/default.yaml"
    mode: Literal["lockstep", "realtime"] = "lockstep"
    speedup: float = 1.0
    lockstep_timeout_s: float = 2.0
    cmd_timeout_s: float = 0.5
    cmd_topic: str = keys.CMD_SAFE
    cmd_msg: Literal["safe_twist", "twist"] = "safe_twist"
    autostart: bool = True
    seed: int = 0
    task: int | None = 0
    poll_s: float = 0.01
    lidar_noise_std: float | None = None

    def validate(self) -> None:
        if (
            self.speedup <= 0
            or self.lockstep_timeout_s <= 0
            or self.cmd_timeout_s <= 0
            or self.poll_s <= 0
        ):
            raise ValueError("speedup, timeouts and poll_s must be positive")


class SimService(Service[SimServiceConfig]):
    """Simulator: PyBullet or fast backend, lockstep or real time."""

    name = "sim"
    config_type = SimServiceConfig

    @classmethod
    def ports(cls, cfg: SimServiceConfig) -> tuple[list[In], list[Out]]:
        msg = SafeTwist if cfg.cmd_msg == "safe_twist" else Twist
        return (
            [
                In(cfg.cmd_topic, msg, "on_cmd", keep_last=cfg.mode == "realtime"),
                In(keys.SIM_EPISODE, EpisodeRequest, "on_episode", query=True),
            ],
            [
                Out(keys.SCAN, Scan),
                Out(keys.ODOM, Odom),
                Out(keys.CLOCK, Clock),
                Out(keys.SIM_TRUTH, SimTruth),
            ],
        )

    def setup(self) -> None:
        c = self.cfg
        self.sim_cfg = with_lidar_noise(load_sim_config(c.sim), c.lidar_noise_std)
        self.scenario_name = c.scenario
        self.world: World = make_world(c.backend, load_scenario(c.scenario), self.sim_cfg)
        self.episode = 0
        self.running = False
        self.timeouts = 0
        self.stale_stops = 0
        self._published_at = 0.0
        self._last_cmd = (0.0, 0.0)
        self._last_cmd_wall = 0.0
        if c.autostart:
            self._start(c.seed, c.task, None, None)
        self.every(c.poll_s, self._tick)

    def teardown(self) -> None:
        self.world.close()

    def _start(
        self, seed: int, task: int | None, peds: int | None, speed: float | None
    ) -> tuple[np.ndarray, np.ndarray]:
        start, goal = self.world.reset(seed, task=task, peds=peds, ped_speed=speed)
        self.episode += 1
        self.running = True
        self._last_cmd = (0.0, 0.0)
        self._last_cmd_wall = time.monotonic()
        self._publish_tick()
        return start, goal

    def _publish_tick(self) -> None:
        w = self.world
        t, k = w.time, w.seq
        rb = w.robot
        x, y, yaw, v, om = w.odom()
        tr = w.truth()
        self.publish(
            keys.SIM_TRUTH,
            SimTruth(
                x=tr.x,
                y=tr.y,
                yaw=tr.yaw,
                pedestrians=tr.pedestrians,
                in_collision=tr.in_collision,
                collisions=tr.collisions,
                episode=self.episode,
                stamp=t,
                seq=k,
            ),
        )
        self.publish(keys.ODOM, Odom(x=x, y=y, yaw=yaw, v=v, w=om, stamp=t, seq=k))
        self.publish(keys.SCAN, rb.scan_message(w.scan(), t, k))
        self.publish(keys.CLOCK, Clock(stamp=t, seq=k, dt=w.config.dt))
        self._published_at = time.monotonic()

    def _advance(self, v: float, w: float) -> None:
        self.world.step(v, w)
        self._publish_tick()

    def on_cmd(self, msg: SafeTwist | Twist) -> None:
        if not self.running:
            return
        if self.cfg.mode == "lockstep":
            if msg.seq != self.world.seq:
                return  # a late command for an earlier tick
            self._advance(msg.v, msg.w)
        else:
            self._last_cmd = (msg.v, msg.w)
            self._last_cmd_wall = time.monotonic()

    def _tick(self) -> None:
        if not self.running:
            return
        now = time.monotonic()
        if self.cfg.mode == "lockstep":
            if now - self._published_at >= self.cfg.lockstep_timeout_s:
                self.timeouts += 1
                self.note_error(
                    "lockstep",
                    "timeout",
                    f"no command for tick {self.world.seq} within {self.cfg.lockstep_timeout_s} s: stepping stopped",
                )
                self._advance(0.0, 0.0)
        elif now - self._published_at >= self.world.config.dt / self.cfg.speedup:
            v, w = self._last_cmd
            if now - self._last_cmd_wall > self.cfg.cmd_timeout_s:
                if (v, w) != (0.0, 0.0):
                    self.stale_stops += 1
                v, w = 0.0, 0.0
            self._advance(v, w)

    def on_episode(self, req: EpisodeRequest) -> EpisodeReply:
        if req.op == "stop":
            self.running = False
            return EpisodeReply(
                ok=True,
                episode=self.episode,
                scenario=self.scenario_name,
                seq=self.world.seq,
                dt=self.world.config.dt,
            )
        if req.op == "info":
            return EpisodeReply(
                ok=True,
                episode=self.episode,
                scenario=self.scenario_name,
                start=self.world.start,
                goal=self.world.goal,
                seq=self.world.seq,
                dt=self.world.config.dt,
            )
        try:
            if req.scenario and req.scenario != self.scenario_name:
                self.world.set_scenario(load_scenario(req.scenario))
                self.scenario_name = req.scenario
            start, goal = self._start(req.seed, req.task, req.peds, req.ped_speed)
        except Exception as e:
            self.note_error(keys.SIM_EPISODE, type(e).__name__, str(e))
            return EpisodeReply(ok=False, error=f"{type(e).__name__}: {e}", episode=self.episode)
        return EpisodeReply(
            ok=True,
            episode=self.episode,
            scenario=self.scenario_name,
            start=start,
            goal=goal,
            seq=self.world.seq,
            dt=self.world.config.dt,
        )


SERVICE = SimService

if __name__ == "__main__":
    raise SystemExit(main(SimService))
