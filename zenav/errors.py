"""One small exception hierarchy for the whole project.

::

    ZenavError
    ├── ConfigError      a config, graph or scenario file is malformed (names file and field)
    │   ├── GraphError   a launch graph does not validate
    │   └── ScenarioError a scenario file is refused
    ├── DecodeError      a bus payload does not decode or fails validation (names the field)
    ├── ModelError       a model file does not match its config
    └── ServiceError     a service failed to start, answer or stay alive
"""

from __future__ import annotations


class ZenavError(Exception):
    """Base of every error zenav raises on purpose."""


class ConfigError(ZenavError):
    """A configuration file or value is invalid.

    Attributes:
        source: the file (or other origin) the bad value came from.
        field: dotted path of the offending field, or "" for the whole document.
        reason: why it was refused.
    """

    def __init__(self, source: str, field: str, reason: str) -> None:
        self.source = source
        self.field = field
        self.reason = reason
        where = f"{source}: {field}" if field else source
        super().__init__(f"{where}: {reason}")

    def __reduce__(self) -> tuple[type, tuple[str, str, str]]:
        # rebuilt from its parts when it crosses a process boundary (report workers, Ray)
        return type(self), (self.source, self.field, self.reason)


class GraphError(ConfigError):
    """A launch graph file is invalid."""


class ScenarioError(ConfigError):
    """A scenario file is invalid."""


class DecodeError(ZenavError):
    """A payload could not be decoded into the expected message.

    Attributes:
        field: the field that failed ("" when the payload as a whole is unreadable).
        reason: why.
    """

    def __init__(self, field: str, reason: str, msg_type: str = "") -> None:
        self.field = field
        self.reason = reason
        self.msg_type = msg_type
        prefix = f"{msg_type}." if msg_type else ""
        super().__init__(f"{prefix}{field or '<payload>'}: {reason}")

    def __reduce__(self) -> tuple[type, tuple[str, str, str]]:
        return type(self), (self.field, self.reason, self.msg_type)


class ModelError(ZenavError):
    """A model file is missing, corrupt, or does not match its config."""


class ServiceError(ZenavError):
    """A service process failed to start, to answer, or vanished."""
