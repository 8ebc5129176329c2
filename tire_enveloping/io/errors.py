"""Exceptions and warnings of the bag reader and writer."""

from __future__ import annotations

from pathlib import Path


class BagError(ValueError):
    """A bag cannot be read or written as asked.

    The message is one line naming the file (and the topic, where one is involved), e.g.
    ``run1.mcap: topic /wheel_center: message 17 is not after message 16 in time``.
    ``path`` and ``topic`` are also kept as attributes for callers that want them.
    """

    def __init__(self, path: str | Path | None, message: str, *, topic: str | None = None) -> None:
        self.path = None if path is None else Path(path)
        self.topic = topic
        where = [] if path is None else [str(path)]
        if topic is not None:
            where.append(f'topic {topic}')
        text = ': '.join([*where, message])
        super().__init__(' '.join(text.split('\n')))


class BagWarning(UserWarning):
    """Something in a bag was repaired or dropped (truncation, unpaired samples, ...).

    The same text is also kept in ``Run.warnings`` / ``Bag.warnings``; filter this category
    (``warnings.simplefilter('ignore', BagWarning)``) to print those lists yourself.
    """


class CrgError(ValueError):
    """An OpenCRG road file cannot be used: missing, unreadable, referencing a missing file, or
    carrying absurd heights. The message is one line naming the file, e.g.
    ``road.crg: references ../data/road_data.crg, which does not exist``.
    """

    def __init__(self, path: str | Path, message: str) -> None:
        self.path = Path(path)
        super().__init__(' '.join(f'{path}: {message}'.split('\n')))
