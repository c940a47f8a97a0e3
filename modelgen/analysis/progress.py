"""Progress bars for long runs: shown on a terminal, silent on a pipe or with ``--quiet``."""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")


def progress(items: Iterable[T], description: str, total: int | None = None) -> Iterator[T]:
    """Iterate over ``items`` with a tqdm bar on stderr when it is a terminal.

    No bar when stderr is not a terminal or when the ``modelgen`` logger is quieter than INFO
    (``--quiet``).
    """
    quiet = not logging.getLogger("modelgen").isEnabledFor(logging.INFO)
    if quiet or not sys.stderr.isatty():
        yield from items
        return
    from tqdm import tqdm

    yield from tqdm(items, desc=description, total=total, file=sys.stderr, leave=False)
