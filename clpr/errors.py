"""One error type for everything a user can get wrong.

The CLI prints ``ClprError`` as a single ``error: ...`` line and exits with status 2; any other
exception is a bug in clpr and keeps its traceback.
"""


class ClprError(Exception):
    """A user-facing error whose message is one line naming the file, row or key at fault."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))  # always one line


class ClprWarning(UserWarning):
    """A one-line warning about a setting that will likely fail later (the CLI prints it as
    ``warning: ...``)."""
