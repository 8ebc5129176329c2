"""The batch subpackage's one error class."""

from __future__ import annotations


class BatchError(ValueError):
    """A catalogue, an option or the engine cannot be used as asked; the message is one line
    naming the file, tyre or worker at fault."""
