"""Errors the simulator raises; each message is one line meant for a user."""


class ConfigError(ValueError):
    """A scene or run configuration that cannot be simulated (validated once, at load)."""


class SimulationError(RuntimeError):
    """A run that stopped because its numbers stopped being physical (names step, disk, cause)."""
