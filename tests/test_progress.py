"""Progress bars: on a terminal only, and never with --quiet."""

from __future__ import annotations

import io
import logging

import pytest

from modelgen.analysis.progress import progress


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def info_logging():
    logger = logging.getLogger("modelgen")
    old = logger.level
    logger.setLevel(logging.INFO)
    yield logger
    logger.setLevel(old)


def test_bar_on_a_terminal(monkeypatch, info_logging) -> None:
    term = FakeTerminal()
    monkeypatch.setattr("sys.stderr", term)
    assert list(progress(range(5), "work")) == list(range(5))
    assert "work" in term.getvalue()


def test_nothing_on_a_pipe(monkeypatch, info_logging) -> None:
    pipe = io.StringIO()
    monkeypatch.setattr("sys.stderr", pipe)
    assert list(progress(range(5), "work")) == list(range(5))
    assert pipe.getvalue() == ""


def test_nothing_when_quiet(monkeypatch, info_logging) -> None:
    term = FakeTerminal()
    monkeypatch.setattr("sys.stderr", term)
    info_logging.setLevel(logging.ERROR)
    assert list(progress(range(5), "work")) == list(range(5))
    assert term.getvalue() == ""


# ``modelgen estimate`` draws its bar through the progress callback it passes to Observer.run.

def test_estimate_callback_draws_a_bar_on_a_terminal(monkeypatch) -> None:
    from modelgen.cli.estimate import _progress
    from modelgen.estimation.observer import PROGRESS_CHUNK

    term = FakeTerminal()
    monkeypatch.setattr("sys.stderr", term)
    total = 2 * PROGRESS_CHUNK + 1
    update = _progress(total, quiet=False)
    assert update is not None
    for done in (PROGRESS_CHUNK, 2 * PROGRESS_CHUNK, total):
        update(done)
    assert f"{total}/{total}" in term.getvalue()


@pytest.mark.parametrize(("terminal", "quiet", "long"), [
    (False, False, True),  # a pipe
    (True, True, True),  # --quiet
    (True, False, False),  # one chunk: nothing to report
])
def test_estimate_callback_is_none_otherwise(monkeypatch, terminal, quiet, long) -> None:
    from modelgen.cli.estimate import _progress
    from modelgen.estimation.observer import PROGRESS_CHUNK

    stream = FakeTerminal() if terminal else io.StringIO()
    monkeypatch.setattr("sys.stderr", stream)
    assert _progress(PROGRESS_CHUNK + (1 if long else 0), quiet=quiet) is None
    assert stream.getvalue() == ""
