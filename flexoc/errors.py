"""Exception types raised by flexoc.

Every error a user can provoke derives from :class:`FlexocError` and from the
matching built-in type, so ``except ValueError`` keeps working.
"""


class FlexocError(Exception):
    """Base class of all flexoc errors."""


class ConfigError(FlexocError, ValueError):
    """A robot or problem file (or dict) is invalid.

    The message names the file, the key path, the value found and what is expected.
    """


class ModelError(FlexocError, ValueError):
    """A request to the model cannot be answered (wrong shape, unknown frame, unstable
    equilibrium, ...)."""


class SolverError(FlexocError, RuntimeError):
    """A numerical solver failed; the message says where and what to try."""
