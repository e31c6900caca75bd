"""High-level planner service: goal in, sub-goal and navigation status out, every tick.

Joins congestion and odom by seq and runs the paper's update rule on them; a tick whose answer
cannot depend on the congestion (the rule gives the same for every update distance perception
can send) is answered on its odometry alone, and only a tick that is due a new sub-goal waits
for its LOMap (perception publishes the maps last). Re-emits the current sub-goal on ticks
without a decision (lockstep protocol).

Watching for the final leg (``final_leg_watch``), each tick's LOMap is shown to the core after
that tick is answered (:meth:`HighLevel.see`), and the next tick is answered only once it has
been, as in-process evaluation does, so a lockstep run gives the same sub-goals: a tick waits
for the previous tick's map only while the goal is within range and driven to by other
sub-goals, and at the lidar rate that map is long in by then. A map that never comes is given
up when a later one arrives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from zenav import keys
from zenav.msg import Congestion, Goal, LoMap, NavStatus, Odom, Subgoal
from zenav.node import In, Out, SeqJoin, Service, check_defer, main
from zenav.perception.core import load_perception_config
from zenav.planning.highlevel import HighLevel, load_highlevel_config, make_subgoal_policy


@dataclass(frozen=True)
class HighLevelServiceConfig:
    """highlevel / perception: core config files. policy: overrides the core's sub-goal
    policy when not empty. goal_topic: where goals come from. mode: lockstep (evaluation,
    tests: each tick's odometry at once, for the tick waits for its sub-goal) or realtime
    (demo, robot). realtime_defer_s: in real time, take each tick's odometry this long after
    it arrives, so that the control path (the lowlevel and the filter, woken by the same
    odometry) has the cores first; a real-time lowlevel acts on the newest sub-goal, which
    answered an earlier tick, and does not wait for this one."""

    highlevel: str = "config/highlevel.yaml"
    perception: str = "config/perception.yaml"
    policy: str = ""
    goal_topic: str = keys.GOAL
    mode: Literal["lockstep", "realtime"] = "lockstep"
    realtime_defer_s: float = 0.0

    def __post_init__(self) -> None:
        check_defer(self.mode, self.realtime_defer_s)


class HighLevelService(Service[HighLevelServiceConfig]):
    """High-level planner: sub-goals by the congestion-based update rule."""

    name = "highlevel"
    config_type = HighLevelServiceConfig

    @classmethod
    def ports(cls, cfg: HighLevelServiceConfig) -> tuple[list[In], list[Out]]:
        return (
            [
                In(keys.LOMAP, LoMap, "on_lomap"),
                In(keys.CONGESTION, Congestion, "on_congestion"),
                In(keys.ODOM, Odom, "on_odom"),
                In(cfg.goal_topic, Goal, "on_goal"),
            ],
            [Out(keys.SUBGOAL, Subgoal), Out(keys.NAV_STATUS, NavStatus)],
        )

    def setup(self) -> None:
        import dataclasses

        hcfg = load_highlevel_config(self.cfg.highlevel)
        if self.cfg.policy:
            hcfg = dataclasses.replace(hcfg, policy=self.cfg.policy)
        pcfg = load_perception_config(self.cfg.perception)
        self.core = HighLevel(hcfg, pcfg, make_subgoal_policy(hcfg, pcfg))
        self.join = SeqJoin([keys.CONGESTION, keys.ODOM])
        self.pcfg = pcfg
        self.maps: dict[int, LoMap] = {}  # the latest ticks' LOMaps, by seq
        self.waiting: dict[int, tuple[Odom, float]] = {}  # ticks due a sub-goal, awaiting a map
        self.answered: dict[int, bool] = {}  # ticks answered before their congestion came
        self.poses: dict[int, tuple[float, float, float]] = {}  # answered ticks' poses
        self.unseen: int | None = None  # an answered tick whose map the core must see first
        self.deferred: tuple[Odom, float] | None = None  # a tick waiting for that

    def on_goal(self, g: Goal) -> None:
        if g.id != self.core.goal_id or self.core.goal is None:
            self.log.info("new goal %d at (%.2f, %.2f)", g.id, g.x, g.y)
            self.core.set_goal(g.x, g.y, g.id)
            self.unseen = None  # the last goal's maps show nothing about this one
            self._release()

    def on_lomap(self, m: LoMap) -> None:
        self.maps[m.seq] = m
        self._forget(self.maps, m.seq)
        if self.unseen is not None and m.seq >= self.unseen:
            # the map awaited, or a later one (that one was lost: nothing to see)
            if m.seq == self.unseen:
                self.core.see(self.poses[m.seq], m.grids[0])
            self.unseen = None
            self._release()
        got = self.waiting.pop(m.seq, None)
        if got is not None:
            self._decide(*got, m)

    def _release(self) -> None:
        """Answer the tick that waited for the core to see the previous tick's map."""
        if self.deferred is not None:
            got, self.deferred = self.deferred, None
            self._ready(*got)

    def on_congestion(self, m: Congestion) -> None:
        self._tick(self.join.add(keys.CONGESTION, m))

    def on_odom(self, m: Odom) -> None:
        if self.cfg.mode == "realtime" and self.cfg.realtime_defer_s > 0.0:
            self.after(self.cfg.realtime_defer_s, lambda: self._odom(m))
        else:
            self._odom(m)

    def _odom(self, m: Odom) -> None:
        got = self.join.add(keys.ODOM, m)
        if got is None and not self.core.needs_congestion(m.stamp, (m.x, m.y, m.yaw)):
            # the rule answers alike for every update distance: no need to wait for it
            self.answered[m.seq] = True
            self._forget(self.answered, m.seq)
            self._ready(m, self.pcfg.update_min)
            return
        self._tick(got)

    def _tick(self, got: dict[str, Any] | None) -> None:
        """A tick's congestion and odometry are in (unless answered on its odometry)."""
        if got is None:
            return
        odom: Odom = got[keys.ODOM]
        if self.answered.pop(odom.seq, False):
            return
        self._ready(odom, got[keys.CONGESTION].update_distance)

    def _ready(self, odom: Odom, update_distance: float) -> None:
        """Answer now unless the update rule wants a new sub-goal, which waits for the tick's
        map (the maps come after, off this path); and, first, for the core to have seen the
        previous tick's map when it watches for the final leg."""
        if self.unseen is not None and self.unseen < odom.seq:
            if self.deferred is None:
                self.deferred = (odom, update_distance)
                return
            # a second tick while that map is still out: it is given up, both are answered
            self.unseen = None
            self._release()
        if not self.core.needs_map(odom.stamp, (odom.x, odom.y, odom.yaw), update_distance):
            self._decide(odom, update_distance, None)
            return
        lomap = self.maps.get(odom.seq)
        if lomap is not None:
            self._decide(odom, update_distance, lomap)
            return
        self.waiting[odom.seq] = (odom, update_distance)
        self._forget(self.waiting, odom.seq)  # older ticks' maps never came: no sub-goal there

    def _forget(self, by_seq: dict[int, Any], seq: int) -> None:
        """Drop the entries of ticks older than the join's window, or a previous episode's."""
        for old in [k for k in by_seq if k < seq - self.join.window or k > seq]:
            del by_seq[old]

    def _decide(self, odom: Odom, update_distance: float, lomap: LoMap | None) -> None:
        d = self.core.step(
            odom.stamp,
            (odom.x, odom.y, odom.yaw),
            lomap.grids[0] if lomap else None,
            lomap.mask if lomap else None,
            update_distance,
        )
        pose = (odom.x, odom.y, odom.yaw)
        if self.core.wants_sight(pose):
            seen = self.maps.get(odom.seq)
            if seen is not None:
                self.core.see(pose, seen.grids[0])
            else:
                self.poses[odom.seq] = pose
                self._forget(self.poses, odom.seq)
                self.unseen = odom.seq
        if d.new:
            self.log.info(
                "sub-goal %d (%s): (%.2f, %.2f) sector %d", d.subgoals, d.reason, d.x, d.y, d.sector
            )
        self.publish(
            keys.SUBGOAL,
            Subgoal(
                x=d.x,
                y=d.y,
                sector=d.sector,
                reason=d.reason,
                goal_id=self.core.goal_id,
                active=d.active,
                stamp=odom.stamp,
                seq=odom.seq,
            ),
        )
        self.publish(
            keys.NAV_STATUS,
            NavStatus(
                state=d.state,
                goal_id=self.core.goal_id,
                distance=d.distance,
                subgoals=d.subgoals,
                stamp=odom.stamp,
                seq=odom.seq,
            ),
        )


SERVICE = HighLevelService

if __name__ == "__main__":
    raise SystemExit(main(HighLevelService))
