"""One error type for everything a user can get wrong.

The CLI prints ``ClprError`` as a single ``error: ...`` line and exits with status 2; any other
exception is a bug in clpr and keeps its traceback. ``ClprWarning``s are one line too.
"""

import sys
import warnings


class ClprError(Exception):
    """A user-facing error whose message is one line naming the file, row or key at fault."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))  # always one line


class ClprWarning(UserWarning):
    """A one-line warning about a setting that will likely fail later (the CLI prints it as
    ``warning: ...``)."""


def print_warnings_as_lines() -> None:
    """Show each ``ClprWarning`` as one ``warning: ...`` line on stderr, not with clpr's source
    line (other warnings as before). For the CLI and for sweep worker processes; idempotent."""
    previous = warnings.showwarning
    if getattr(previous, "clpr_lines", False):
        return

    def show(message, category, filename, lineno, file=None, line=None) -> None:
        if issubclass(category, ClprWarning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            previous(message, category, filename, lineno, file, line)

    show.clpr_lines = True
    warnings.showwarning = show
