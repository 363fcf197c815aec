"""The exception a command raises for a user-facing failure (printed as one line, exit 2)."""


class CommandError(Exception):
    """A user-facing failure of a command; the message is printed as one line."""
