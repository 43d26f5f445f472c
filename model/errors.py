"""The error tree of ``model``: every invalid argument raises ``ParameterError``."""


class ModelError(Exception):
    """Base class of every error raised by ``model``."""


class ParameterError(ModelError, ValueError):
    """An argument is out of its domain; the message names it and its value."""


class SimulationError(ModelError, RuntimeError):
    """A simulation could not be carried out (diverged, not finite)."""
