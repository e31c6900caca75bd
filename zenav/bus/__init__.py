"""Bus seam: :class:`Bus` with Zenoh and in-memory implementations."""

from zenav.bus.base import Bus, Handle, Query, key_matches
from zenav.bus.memory import MemoryBus

__all__ = ["Bus", "Handle", "MemoryBus", "Query", "key_matches"]
