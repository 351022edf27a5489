"""The project's exception tree.

Raised at start-up and by offline tools only; the hot loop never raises (it counts faults).
"""


class MufricError(Exception):
    """Base of every error this package raises on purpose."""


class ConfigError(MufricError):
    """A configuration, profile or vehicle file is missing, malformed or inconsistent.

    The message names the file and the key (or line) at fault.
    """


class DbcError(ConfigError):
    """A DBC file cannot be loaded, or lacks a message or signal the configuration names."""


class ModelError(ConfigError):
    """A model file is missing, malformed or does not match the estimator."""


class TraceError(MufricError):
    """A trace file cannot be read (strict mode names file and line)."""


class BusError(MufricError):
    """A CAN bus cannot be opened."""
