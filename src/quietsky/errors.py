"""User-facing errors: one base class, so every bad input ends as one message and exit 2.

Every error a user can cause (a bad scenario, argument, checkpoint, directory or request that
exceeds a limit) derives from :class:`QuietskyError`; the CLI prints ``error: <message>`` and
exits with status 2 for all of them, and only genuine bugs show a traceback. The classes that
existed before keep their builtin bases too (``ScenarioError`` is still a ``ValueError``).
Errors are picklable with their message, so one raised in a worker process reaches the driver
intact.
"""

from __future__ import annotations


class QuietskyError(Exception):
    """Base of every user-facing error."""


class ConfigError(QuietskyError, ValueError):
    """An argument or configuration value is out of range or inconsistent."""


class LimitError(QuietskyError, ValueError):
    """A request would exceed one of the limits of :mod:`quietsky.limits`."""


class LockError(QuietskyError, RuntimeError):
    """Another live process holds the run directory (or cell) this one needs."""


class IntegrityError(QuietskyError, RuntimeError):
    """A file's content does not match the hash recorded for it, or holds invalid values."""


class UnknownArgumentError(ConfigError, TypeError):
    """A keyword argument that the configuration does not have (a TypeError, as Python's own)."""


class DataError(QuietskyError, ValueError):
    """A file quietsky wrote earlier (a run's or sweep's records) is missing or damaged."""


class TrajectoryError(QuietskyError, ValueError):
    """A file is not a readable quietsky trajectory (:mod:`quietsky.viz.trajectory`)."""
