"""Atomic, no-clobber output (modelgen.io.atomic) and the writers built on it."""

from __future__ import annotations

import os

import numpy as np
import pytest

import modelgen.io.csv as mcsv
from modelgen.errors import ModelgenError
from modelgen.io import erd
from modelgen.io.atomic import OutputExistsError, atomic_open, atomic_path


def _listing(directory):
    return sorted(os.listdir(directory))


def test_new_file_is_written(tmp_path):
    target = tmp_path / "out.txt"
    with atomic_open(target) as handle:
        handle.write("hello\n")
    assert target.read_text() == "hello\n"
    assert _listing(tmp_path) == ["out.txt"]


def test_existing_file_refused_and_untouched(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(OutputExistsError, match=r"out\.txt.*use --force") as info:
        with atomic_open(target) as handle:
            handle.write("new")
    assert isinstance(info.value, ModelgenError) and isinstance(info.value, FileExistsError)
    assert target.read_text() == "old"
    assert _listing(tmp_path) == ["out.txt"]


def test_force_replaces(tmp_path):
    target = tmp_path / "out.bin"
    target.write_bytes(b"old")
    with atomic_open(target, "wb", force=True) as handle:
        handle.write(b"new")
    assert target.read_bytes() == b"new"
    assert _listing(tmp_path) == ["out.bin"]


@pytest.mark.parametrize("existing", [False, True])
def test_failure_midway_leaves_no_temp_and_old_file(tmp_path, existing):
    target = tmp_path / "out.txt"
    if existing:
        target.write_text("old")
    with pytest.raises(RuntimeError, match="disk on fire"):
        with atomic_open(target, force=True) as handle:
            handle.write("half of the new con")
            raise RuntimeError("disk on fire")
    assert _listing(tmp_path) == (["out.txt"] if existing else [])
    if existing:
        assert target.read_text() == "old"


def test_target_appearing_during_write_is_not_clobbered(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(OutputExistsError):
        with atomic_path(target) as tmp:
            tmp.write_text("mine")
            target.write_text("someone else's")
    assert target.read_text() == "someone else's"
    assert _listing(tmp_path) == ["out.txt"]


def test_temp_has_target_suffix_and_mode_follows_umask(tmp_path):
    target = tmp_path / "data.mf4"
    with atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.suffix == ".mf4"
        tmp.write_bytes(b"x")
    umask = os.umask(0)
    os.umask(umask)
    assert (target.stat().st_mode & 0o777) == (0o666 & ~umask)


def test_csv_writer_failure_keeps_old_file(tmp_path, monkeypatch):
    target = tmp_path / "m.csv"
    target.write_text("old")

    def broken_rows(data):  # the disk fills while the rows are produced
        raise OSError("no space left on device")

    monkeypatch.setattr(mcsv, "_format_rows", broken_rows)
    t = np.arange(3.0)
    with pytest.raises(OSError, match="no space"):
        mcsv.write_measurement_csv(target, t, {"speed_mps": t}, force=True)
    assert target.read_text() == "old"
    assert _listing(tmp_path) == ["m.csv"]


def test_erd_writer_refuses_existing(tmp_path):
    target = tmp_path / "p.erd"
    target.write_text("old")
    profile = erd.profile_from_arrays(0.25, {"left": np.zeros(4)})
    with pytest.raises(OutputExistsError, match="use --force"):
        erd.write_erd(target, profile)
    assert target.read_text() == "old"
    erd.write_erd(target, profile, force=True)
    assert target.read_text().startswith("ERDFILEV2.00")
