"""``zenav goal``: send a navigation goal to a running graph and follow it to the end.

The goal is re-sent until the high-level planner acknowledges it (its ``nav/status`` names the
goal's id), so a goal sent while the link is still coming up is not lost. With ``wait`` the
status is followed until ``reached`` or ``failed`` (or the time limit).
"""

from __future__ import annotations

import queue
import time
from dataclasses import dataclass
from typing import Any, TextIO

from zenav import keys
from zenav.bus.base import Bus
from zenav.errors import ServiceError
from zenav.msg import EpisodeReply, EpisodeRequest, Goal, NavStatus, decode, encode


@dataclass(frozen=True)
class GoalResult:
    """state: the last status (``reached``, ``failed``, ``navigating``, or ``unacknowledged``);
    distance: to the goal then [m]; wall_s: how long it took; subgoals: chosen so far."""

    goal: tuple[float, float]
    goal_id: int
    state: str
    distance: float
    subgoals: int
    wall_s: float

    def to_dict(self) -> dict[str, Any]:
        return {
            "goal": list(self.goal),
            "goal_id": self.goal_id,
            "state": self.state,
            "distance": self.distance,
            "subgoals": self.subgoals,
            "wall_s": round(self.wall_s, 2),
        }


def sim_goal(bus: Bus, ns: str, timeout: float, retry_s: float = 0.5) -> tuple[float, float]:
    """The goal of the sim's current episode (its ``sim/episode`` info), asking again every
    ``retry_s`` until ``timeout`` while no sim answers (it may still be starting)."""
    key = keys.key(ns, keys.SIM_EPISODE)
    deadline = time.monotonic() + timeout
    replies: list[tuple[str, bytes]] = []
    while not replies and time.monotonic() < deadline:
        replies = bus.query(key, encode(EpisodeRequest(op="info")), max(0.1, min(5.0, timeout)))
        if not replies:
            time.sleep(retry_s)
    if not replies:
        raise ServiceError(f"no sim answered {key} within {timeout} s")
    rep = decode(replies[0][1], EpisodeReply)
    if not rep.ok:
        raise ServiceError(f"the sim refused the episode info: {rep.error}")
    return float(rep.goal[0]), float(rep.goal[1])


def send_goal(
    bus: Bus,
    ns: str,
    goal: tuple[float, float],
    goal_id: int,
    wait: bool,
    timeout: float,
    repeat_s: float = 1.0,
    console: TextIO | None = None,
) -> GoalResult:
    """Publish the goal until acknowledged; with ``wait`` follow it to the end."""
    events: queue.SimpleQueue[bytes] = queue.SimpleQueue()
    handle = bus.subscribe(keys.key(ns, keys.NAV_STATUS), lambda _k, p: events.put(p))
    t0 = time.monotonic()
    last_put = -repeat_s
    acked = False
    status: NavStatus | None = None
    last_state = ""
    try:
        while time.monotonic() - t0 < timeout:
            now = time.monotonic()
            if not acked and now - last_put >= repeat_s:
                bus.put(keys.key(ns, keys.GOAL), encode(Goal(x=goal[0], y=goal[1], id=goal_id)))
                last_put = now
            try:
                st = decode(events.get(timeout=0.1), NavStatus)
            except queue.Empty:
                continue
            if st.goal_id != goal_id:
                continue
            status, acked = st, True
            if console is not None and st.state != last_state:
                console.write(f"[goal] {st.state}: {st.distance:.2f} m to go\n")
                console.flush()
                last_state = st.state
            if not wait or st.state in ("reached", "failed"):
                break
    finally:
        handle.undeclare()
    return GoalResult(
        goal=goal,
        goal_id=goal_id,
        state=status.state if status else "unacknowledged",
        distance=status.distance if status else float("nan"),
        subgoals=status.subgoals if status else 0,
        wall_s=time.monotonic() - t0,
    )
