"""The project's base error: a problem to report to the user in one line, no traceback."""


class BhaError(Exception):
    """A user mistake (bad argument, bad file) or an environment problem the user can fix.

    The `bha` command prints ``bha: error: <message>`` and exits with status 2.
    """
