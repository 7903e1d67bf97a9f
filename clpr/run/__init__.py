"""What a run leaves on disk, and its one reader and writer: ``RunFolder`` (the layout and every
file's format) and ``Checkpoint`` (the schema of a run's state)."""

from clpr.run.checkpoint import Checkpoint
from clpr.run.folder import RunFolder

__all__ = ["Checkpoint", "RunFolder"]
