"""Exceptions that the command line turns into exit codes.

`ConfigError` is *bad input*: a file, key or value the user supplied is wrong.
Its message is one line that names the file (when there is one), the key and the
allowed range. The CLI prints it to stderr without a traceback and exits with 2.
"""

from __future__ import annotations

import warnings

__all__ = ["ConfigError", "ConfigWarning"]


class ConfigError(ValueError):
    """Bad user input (file, key or value); the CLI exits with status 2.

    Parameters
    ----------
    message : str
        What is wrong and what is allowed, e.g. ``"m11 must be > 0 (got -3.0)"``.
    source : str, optional
        The file (or ``--set`` option) the value came from; prefixed to the message.
    key : str, optional
        The dotted key, e.g. ``"mass.m11"``; prefixed to the message.
    """

    def __init__(self, message: str, *, source: str | None = None, key: str | None = None):
        self.source = source
        self.key = key
        self.reason = message
        where = ": ".join(p for p in (source, key) if p)
        text = f"{where}: {message}" if where else message
        super().__init__(" ".join(text.split()))  # always one line


class ConfigWarning(UserWarning):
    """Input that works but is probably not what the user meant (e.g. a turn tighter than the
    vehicle can fly). The CLI prints it as one line ``auv-mj: warning: ...`` on stderr."""


warnings.filterwarnings("once", category=ConfigWarning)   # one line per distinct message, wherever raised
