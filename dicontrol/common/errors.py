"""The one small exception tree of dic. Each error names the bad value and what is valid."""


class DicError(Exception):
    """Base of every error raised on purpose by dic."""


class ConfigError(DicError, ValueError):
    """A configuration or command-line value is invalid (wrong length, range, name)."""


class WireError(DicError, ValueError):
    """A message received on the bus is malformed or out of range; it is never applied."""


class BusTimeout(DicError, TimeoutError):
    """A wait across processes ran out; the message says what to check."""


class ModelError(DicError, ValueError):
    """A robot's model file or catalogue entry is unusable; the message names the file and what is wrong."""


QUOTED_CHARS = 200  # the most of a refused value a message quotes [characters]


def quoted(value: object, limit: int = QUOTED_CHARS) -> str:
    """``repr(value)`` for a refusal message, cut to ``limit`` characters (saying how long it was), so that a
    huge value cannot make a huge message."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text):,} characters)"
