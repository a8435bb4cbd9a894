"""The bag package's error type."""
from bha_ros.errors import BhaError


class BagError(BhaError):
    """A bag cannot be written or read: it exists already, is missing, is damaged, or a
    topic/type asked for is not in it. The message says which bag and what was wrong."""


class BagWriteError(BagError):
    """The disk refused a write (full, removed, read-only): the bag takes no more messages.
    The message names the bag and the OS's reason."""
