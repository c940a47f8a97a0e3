"""A writer killed mid-write (SIGKILL: no cleanup runs) leaves the previous complete file in
place, never a partial one: outputs go to a temporary file that is renamed when complete."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

WRITER = r"""
import sys
import numpy as np
from modelgen.io.csv import write_measurement_csv
n = 3_000_000
t = np.arange(n) * 1e-3
write_measurement_csv(sys.argv[1], t, {"speed_mps": np.full(n, 20.0),
                                      "z_m": np.sin(t), "w_m": np.cos(t)}, force=True)
print("done")
"""


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL (POSIX)")
def test_a_killed_writer_leaves_the_previous_file(tmp_path):
    target = tmp_path / "estimate.csv"
    previous = b"# format: modelgen.measurement/1\ntime_s,speed_mps\n0,1\n1,1\n"
    target.write_bytes(previous)
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(target)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    temp = []
    while time.monotonic() < deadline:  # wait until the temporary file is being written
        temp = [p for p in tmp_path.iterdir() if p.name.startswith(".estimate.csv.")]
        if temp and temp[0].stat().st_size > 1_000_000:
            break
        if proc.poll() is not None:
            pytest.fail(f"the writer finished before it could be killed: {proc.stderr.read()!r}")
        time.sleep(0.01)
    else:
        proc.kill()
        pytest.fail("the writer never started writing")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert target.read_bytes() == previous  # untouched, not partial
    assert temp and temp[0].stat().st_size > 0  # the partial write went to the temporary file
