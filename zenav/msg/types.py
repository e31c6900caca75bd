"""Every payload on the bus, one frozen dataclass each.

Conventions (DESIGN): SI units, radians, REP 103 axes (x forward, y left, yaw counter-clockwise).
``stamp`` is sim time in seconds (wall time on a real robot); ``seq`` is the lockstep tick the
message belongs to. Poses, goals and sub-goals are in the odom frame (fixed in the world).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from zenav.errors import DecodeError
from zenav.msg.codec import (
    Message,
    angle,
    array,
    boolean,
    integer,
    optional_integer,
    optional_real,
    real,
    text,
)

NAV_STATES = ("idle", "navigating", "reached", "failed")
SUBGOAL_REASONS = ("new_goal", "reached", "timeout", "sighted", "lost", "hold", "final")
EPISODE_OPS = ("reset", "stop", "info")
LOMAP_CELLS = (0, 1, 2)  # free, occupied, unknown


@dataclass(frozen=True, eq=False)
class Clock(Message):
    """Sim clock tick. stamp: sim time [s]; seq: tick index; dt: step length [s]."""

    TAG = "clock"
    stamp: float = real(0)
    seq: int = integer(0)
    dt: float = real(0)


@dataclass(frozen=True, eq=False)
class Scan(Message):
    """Planar lidar scan in the robot (base) frame.

    ranges: float32[n] [m]; ``inf`` = no return within range, ``NaN`` = invalid beam.
    angle_min: bearing of beam 0 [rad], counter-clockwise from x forward.
    angle_increment: bearing step between beams [rad] (> 0).
    range_min, range_max: valid range limits [m].
    """

    TAG = "scan"
    ranges: np.ndarray = array("f4", (None,), lo=0.0, allow_nan=True, allow_inf=True)
    angle_min: float = angle()
    angle_increment: float = real(1e-6, 2 * np.pi)
    range_min: float = real(0)
    range_max: float = real(0)
    stamp: float = real(0)
    seq: int = integer(0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.range_max <= self.range_min:
            raise DecodeError("range_max", "must exceed range_min", self.TAG)
        if self.ranges.size == 0:
            raise DecodeError("ranges", "empty scan", self.TAG)


@dataclass(frozen=True, eq=False)
class Odom(Message):
    """Robot pose and twist in the odom frame.

    x, y [m]; yaw [rad]; v: forward speed [m/s]; w: yaw rate [rad/s].
    """

    TAG = "odom"
    x: float = real()
    y: float = real()
    yaw: float = angle()
    v: float = real()
    w: float = real()
    stamp: float = real(0)
    seq: int = integer(0)


@dataclass(frozen=True, eq=False)
class Goal(Message):
    """Navigation goal in the odom frame: x, y [m]; id identifies it in status and sub-goals."""

    TAG = "goal"
    x: float = real()
    y: float = real()
    id: int = integer(0)
    stamp: float = real(0, default=0.0)


@dataclass(frozen=True, eq=False)
class LoMap(Message):
    """Egocentric local obstacle maps (LOMap), robot at the grid centre, x forward = +row up.

    grids: uint8[k, H, W], newest first: 0 free, 1 occupied, 2 unknown. k <= 4 history maps
    taken at the last high-level decisions. resolution: cell size [m].
    mask: bool[225] allowed sub-goal sectors (15 distance x 15 angle, row-major by distance).
    invalid_fraction: share of beams in the scan that were invalid (NaN); ``degraded`` when above
    the configured limit.
    """

    TAG = "lomap"
    grids: np.ndarray = array("u1", (None, None, None), lo=0, hi=2)
    resolution: float = real(1e-3)
    mask: np.ndarray = array("?", (None,))
    invalid_fraction: float = real(0, 1)
    degraded: bool = boolean()
    stamp: float = real(0)
    seq: int = integer(0)


@dataclass(frozen=True, eq=False)
class Obstacles(Message):
    """Low-level obstacle encoding.

    pooled: float32[36] min-pooled scan [m] (1080 -> 36, min of each 30 beams).
    points: float32[k, 2] obstacles within d_s as (d [m], theta [rad]) sorted by threat:
    farthest first, nearest last (ties by theta). k is at most the configured cap.
    degraded: the scan had too many unknown beams to trust.
    """

    TAG = "obstacles"
    pooled: np.ndarray = array("f4", (None,), lo=0.0)
    points: np.ndarray = array("f4", (None, 2))
    degraded: bool = boolean()
    stamp: float = real(0)
    seq: int = integer(0)


@dataclass(frozen=True, eq=False)
class Congestion(Message):
    """Congestion C^t (dimensionless, >= 0) and the sub-goal update distance d_u [m]."""

    TAG = "congestion"
    congestion: float = real(0)
    update_distance: float = real(0)
    stamp: float = real(0)
    seq: int = integer(0)


@dataclass(frozen=True, eq=False)
class Subgoal(Message):
    """Current sub-goal in the odom frame: x, y [m].

    sector: chosen sector index 0..224, or -1 when the sub-goal is the goal itself.
    reason: why it was (re)chosen; "hold" re-emits the current one on a tick with no decision.
    goal_id: the goal it serves; active: false when there is nothing to drive to.
    """

    TAG = "subgoal"
    x: float = real()
    y: float = real()
    sector: int = integer(-1, 224)
    reason: str = text(SUBGOAL_REASONS)
    goal_id: int = integer(0)
    active: bool = boolean()
    stamp: float = real(0)
    seq: int = integer(0)


@dataclass(frozen=True, eq=False)
class Twist(Message):
    """Velocity command in the robot frame: v forward [m/s], w yaw rate [rad/s]."""

    TAG = "twist"
    v: float = real()
    w: float = real()
    stamp: float = real(0)
    seq: int = integer(0)


@dataclass(frozen=True, eq=False)
class SafeTwist(Message):
    """Velocity command after the safety filter.

    v [m/s], w [rad/s]; factor: applied speed scale in [0, 1] (1 = untouched);
    reason: why it was scaled ("" when untouched).
    """

    TAG = "safe_twist"
    v: float = real()
    w: float = real()
    factor: float = real(0, 1)
    reason: str = text(default="")
    stamp: float = real(0, default=0.0)
    seq: int = integer(0, default=0)


@dataclass(frozen=True, eq=False)
class SafetyEvent(Message):
    """One safety intervention: kind (stop/slowdown/approach/evade/stale), speed factor in [0, 1],
    time to collision [s] (``ttc`` < 0 when none predicted), reason text, running count."""

    TAG = "safety_event"
    kind: str = text(("stop", "slowdown", "approach", "evade", "stale"))
    factor: float = real(0, 1)
    ttc: float = real()
    reason: str = text()
    count: int = integer(0)
    stamp: float = real(0)
    seq: int = integer(0)


@dataclass(frozen=True, eq=False)
class NavStatus(Message):
    """Navigation state for the user: state in idle/navigating/reached/failed, goal id,
    distance to goal [m], sub-goals chosen so far, and a free-text detail."""

    TAG = "nav_status"
    state: str = text(NAV_STATES)
    goal_id: int = integer(0)
    distance: float = real(0)
    subgoals: int = integer(0)
    detail: str = text(default="")
    stamp: float = real(0, default=0.0)
    seq: int = integer(0, default=0)


@dataclass(frozen=True, eq=False)
class SimTruth(Message):
    """Ground truth from the simulator, for evaluation only (never for control).

    x, y [m], yaw [rad]: true pose in the world (= odom) frame.
    pedestrians: float32[p, 4] (x, y, vx, vy) [m, m/s].
    in_collision: the robot touches an obstacle or pedestrian now.
    collisions: count of collision events (contact beginnings) this episode.
    """

    TAG = "sim_truth"
    x: float = real()
    y: float = real()
    yaw: float = angle()
    pedestrians: np.ndarray = array("f4", (None, 4))
    in_collision: bool = boolean()
    collisions: int = integer(0)
    episode: int = integer(0)
    stamp: float = real(0)
    seq: int = integer(0)


@dataclass(frozen=True, eq=False)
class EpisodeRequest(Message):
    """Episode control query to the sim.

    op: "reset" starts an episode, "stop" ends it, "info" only reports.
    scenario: shipped name or file path ("" keeps the current). task: task index (None =
    sample with the seed). seed: episode seed. peds / ped_speed [m/s]: override the scenario's
    pedestrian count and desired speed (None = the scenario's).
    """

    TAG = "episode_request"
    op: str = text(EPISODE_OPS)
    scenario: str = text(default="")
    task: int | None = optional_integer(0)
    seed: int = integer(0, default=0)
    peds: int | None = optional_integer(0)
    ped_speed: float | None = optional_real(0)


@dataclass(frozen=True, eq=False)
class EpisodeReply(Message):
    """Answer to an EpisodeRequest: ok, error text, episode index, the task's start pose
    (x, y, yaw) and goal (x, y) in the odom frame, the sim tick and step length [s]."""

    TAG = "episode_reply"
    ok: bool = boolean()
    error: str = text(default="")
    episode: int = integer(0, default=0)
    scenario: str = text(default="")
    start: np.ndarray = array("f8", (3,), zeros=True)
    goal: np.ndarray = array("f8", (2,), zeros=True)
    seq: int = integer(0, default=0)
    dt: float = real(0, default=0.0)


@dataclass(frozen=True, eq=False)
class OracleRequest(Message):
    """Shortest-path query: scenario name or file, start and goal (x, y) [m] in the world."""

    TAG = "oracle_request"
    scenario: str = text()
    start: np.ndarray = array("f8", (2,))
    goal: np.ndarray = array("f8", (2,))


@dataclass(frozen=True, eq=False)
class OracleReply(Message):
    """Shortest-path answer: ok, error, A* length and best (any-angle/OMPL) length [m], path
    float64[k, 2] [m] (empty when unreachable)."""

    TAG = "oracle_reply"
    ok: bool = boolean()
    error: str = text(default="")
    astar_length: float = real(0, default=0.0)
    length: float = real(0, default=0.0)
    path: np.ndarray = array("f8", (None, 2), zeros=True)


@dataclass(frozen=True, eq=False)
class ServiceStatus(Message):
    """Periodic health of a service: counters since start and the last error."""

    TAG = "service_status"
    service: str = text()
    state: str = text(("starting", "running", "stopping"))
    received: int = integer(0)
    published: int = integer(0)
    dropped: int = integer(0)
    uptime: float = real(0)
    last_error: str = text(default="")
