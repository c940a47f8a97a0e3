"""Shared fixtures: files of the shared real data (``../shared/data``, see its README.md).

``belgian_block_crg`` is the intact Belgian-block surface, ``belgian_block_intact.crg``; the
shared ``belgian_block.crg`` beside it is the damaged upstream copy (CR bytes lost), which the
reader must refuse (``tests/test_io_crg.py``).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from _shared import data_file


@pytest.fixture(scope="session")
def shared_file():
    """``shared_file("opencrg/x.crg")``: the path; skip if absent, fail if absent under CI=true."""
    return data_file


@pytest.fixture(scope="session")
def belgian_block_crg(shared_file) -> Path:
    """The intact Belgian-block surface of the shared data."""
    return shared_file("opencrg/belgian_block_intact.crg")


def _register_hypothesis_profiles() -> None:
    """``--hypothesis-profile=long``: the deep fuzz runs (tests/test_fuzz.py reads it too)."""
    from hypothesis import settings

    settings.register_profile("long", max_examples=10_000, deadline=None)


_register_hypothesis_profiles()
