"""Errors that the command line turns into one line and exit status 2."""


class InputError(ValueError):
    """Bad user input: the message says what is wrong and how to fix it."""


class RoundingModeError(RuntimeError):
    """The process's floating-point rounding mode is not round-to-nearest, which
    every enclosure of :mod:`certify.intervals` assumes (a library imported in the
    same process may have changed it: Codac sets it upwards on import)."""
