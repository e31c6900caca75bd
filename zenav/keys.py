"""The only place that spells Zenoh key expressions.

Every key lives under ``zenav/{ns}/`` where ``ns`` is the robot namespace (default ``tb3``).
Services name their inputs and outputs by *topic* (the part after the namespace, e.g.
``"cmd/raw"``) in their configs; :func:`key` turns a topic into the full key expression.
"""

from __future__ import annotations

import re

PREFIX = "zenav"
DEFAULT_NS = "tb3"

# Topics (relative to the namespace); see docs/architecture.md for who publishes what.
CLOCK = "clock"
SCAN = "scan"
ODOM = "odom"
GOAL = "goal"
LOMAP = "perception/lomap"
OBSTACLES = "perception/obstacles"
CONGESTION = "perception/congestion"
SUBGOAL = "plan/subgoal"
CMD_RAW = "cmd/raw"
CMD_SAFE = "cmd/safe"
NAV_STATUS = "nav/status"
SIM_TRUTH = "sim/truth"
SIM_EPISODE = "sim/episode"
SAFETY_EVENT = "safety/event"
ALIVE = "alive"
STATUS = "status"

_NS_RE = re.compile(r"^[A-Za-z0-9_\-]+$")
_TOPIC_RE = re.compile(r"^[A-Za-z0-9_\-]+(/[A-Za-z0-9_\-]+)*$")


def check_ns(ns: str) -> str:
    """Validate a robot namespace (one key chunk: letters, digits, ``_``, ``-``)."""
    if not _NS_RE.match(ns):
        raise ValueError(f"invalid robot namespace {ns!r}: use letters, digits, '_' or '-'")
    return ns


def check_topic(topic: str) -> str:
    """Validate a topic (chunks of letters, digits, ``_``, ``-`` joined by ``/``)."""
    if not _TOPIC_RE.match(topic):
        raise ValueError(f"invalid topic {topic!r}")
    return topic


def key(ns: str, topic: str) -> str:
    """Full key expression of ``topic`` for robot ``ns``: ``zenav/{ns}/{topic}``."""
    return f"{PREFIX}/{check_ns(ns)}/{check_topic(topic)}"


def alive(ns: str, service: str) -> str:
    """Liveliness token of a service: ``zenav/{ns}/alive/{service}``."""
    return key(ns, f"{ALIVE}/{service}")


def alive_all(ns: str) -> str:
    """Key expression matching every liveliness token of robot ``ns``."""
    return f"{PREFIX}/{check_ns(ns)}/{ALIVE}/*"


def status(ns: str, service: str) -> str:
    """Periodic status of a service: ``zenav/{ns}/status/{service}``."""
    return key(ns, f"{STATUS}/{service}")


def status_all(ns: str) -> str:
    """Key expression matching every service status of robot ``ns``."""
    return f"{PREFIX}/{check_ns(ns)}/{STATUS}/*"


def everything(ns: str) -> str:
    """Every zenav key of robot ``ns`` (for recording)."""
    return f"{PREFIX}/{check_ns(ns)}/**"


def oracle() -> str:
    """Oracle queryable: ``zenav/oracle/path``; scenario travels in the payload."""
    return f"{PREFIX}/oracle/path"


def oracle_all() -> str:
    """Key expression the oracle declares its queryable on."""
    return f"{PREFIX}/oracle/**"


def service_of_alive(key_expr: str) -> str:
    """The service name in a liveliness key ``zenav/{ns}/alive/{service}``."""
    return key_expr.rsplit("/", 1)[-1]
