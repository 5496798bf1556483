"""Errors a user can cause, as one family: the CLI prints one line naming the thing, exit 2.

Every layer may raise these (this module imports nothing of ours). Anything else that
escapes a command is our bug and keeps its traceback.
"""

from __future__ import annotations


class UserError(Exception):
    """Something the user asked for cannot be done: a bad config, a port in use, a missing file.

    The message names the thing (the key, the endpoint, the path) and is shown as is.
    """


class ConfigError(UserError, ValueError):
    """A configuration that cannot be used; the message names the key."""
