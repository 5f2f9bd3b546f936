"""Exceptions shared by the library and the command line."""

from __future__ import annotations


class BeamtrackError(Exception):
    """Base class of every error beamtrack reports to its user."""


class InputError(BeamtrackError):
    """Bad user input: a scenario file, a field of it, or a command-line value.

    The command line prints it as one line, ``error: FILE: FIELD: what is wrong``, and exits 2.

    Parameters
    ----------
    source
        The file (or argument) the bad value came from.
    field
        Dotted path of the field inside the source, e.g. ``beams[2].a``.
    message
        What is wrong, in a few words.
    """

    def __init__(self, source: str, field: str, message: str) -> None:
        self.source = source
        self.field = field
        self.message = message
        super().__init__(f"{source}: {field}: {message}")

    def __reduce__(self) -> tuple[type[InputError], tuple[str, str, str]]:
        """Picklable, so that errors cross process boundaries (parallel runs) intact."""
        return (InputError, (self.source, self.field, self.message))


class StageError(BeamtrackError):
    """A stage could not complete for a reason other than bad input (exit code 1)."""
