"""CI job: the compiled core under AddressSanitizer + UndefinedBehaviorSanitizer, and under
valgrind. Run by .ci/run after the test suite; exit 1 on any finding.

1. Build the extension (cext/ + generated/) with ``-fsanitize=address,undefined
   -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g`` into ``build/asan`` and run
   the extension, core-vs-reference and lanes tests against it, the ASan runtime preloaded
   (``LD_PRELOAD``). Leak detection is off there: the interpreter itself (not ASan-built)
   keeps memory until exit; leaks are valgrind's part.
2. Run a short drive through every observer of the quarter car (both precisions, scalar and
   SIMD lanes), the compiled model and the truth simulator under ``valgrind --leak-check=full``
   on the normal build. The interpreter and the dynamic loader report findings of their own
   (Python's allocations kept at exit, glibc's loader reading past strings): only findings
   with a frame in modelgen's extension module count, and they must be zero.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ASAN_FLAGS = ("-fsanitize=address,undefined", "-fno-sanitize-recover=undefined",
              "-fno-omit-frame-pointer", "-g", "-O1")
DRIVE = r"""
import numpy as np
from modelgen import _core
from modelgen.estimation.observer import Observer
from modelgen.runtime.aligned import aligned_empty
from modelgen.runtime.core import compiled_model
from modelgen.world.scenarios import scenario
meas = scenario("quarter-car", length_m=6.0).simulate()  # the truth simulator and model
pieces = [meas] * 12  # lanes groups with padded lanes: 8 + 4 in double, 12 of 16 in float
for method in ("smo1", "sta", "hosm", "hosm-model"):
    for precision in ("f64", "f32"):
        obs = Observer("quarter_car", method, precision=precision)
        obs.run(meas, check=False)
        obs.run_many(pieces, check=False)
        obs.run_roads(pieces)  # the lanes writing selected outputs and the last state
        if precision == "f32":  # float32 arrays end to end, written in place and streamed
            obs.run_many(pieces, check=False, dtype=np.float32)
            obs.run_roads(pieces, dtype=np.float32)
            name, info = obs.core_name, _core.info(obs.core_name)
            n, L = 50, info["lanes"]
            args = [np.zeros((1, info["nx"], L), np.float32),
                    np.full((1, n, info["ny"], L), 1e-3, np.float32),
                    np.ones((L, info["np"])), np.full((L, 1), 1e-3),
                    aligned_empty((1, n, info["nx"], L), np.float32),
                    aligned_empty((1, n, info["nout"], L), np.float32)]
            _core.run_lanes(name, *args, stream=True)  # aligned: the streamed copy
print("drive done")
"""


def build_asan(out: Path) -> Path:
    from modelgen.codegen.compile import compile_extension

    out.mkdir(parents=True, exist_ok=True)
    sources = sorted((ROOT / "generated").rglob("*.c"))
    return compile_extension("_core", sources, ROOT / "generated", out, extra_flags=ASAN_FLAGS)


def run_asan(module_dir: Path) -> int:
    runtime = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True,
                             text=True, check=True).stdout.strip()
    env = {**os.environ, "LD_PRELOAD": runtime,
           "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=1:strict_string_checks=1",
           "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"}
    code = (f"import sys, modelgen; modelgen.__path__.insert(0, {str(module_dir)!r}); "
            "import modelgen._core as c; "
            f"assert c.__file__.startswith({str(module_dir)!r}), c.__file__; "
            "import pytest; sys.exit(pytest.main(['-q', '-p', 'no:cacheprovider', "
            "'tests/test_extension.py', 'tests/test_core_vs_oracle.py', "
            "'tests/test_fuzz.py::test_core_refuses_shared_memory', "
            "'tests/test_lanes.py::test_every_lane_equals_the_scalar_core', "
            "'tests/test_lanes.py::test_run_lanes_refuses_bad_arguments', "
            "'tests/test_lanes.py::test_road_only_lanes_equal_the_scalar_core', "
            "'tests/test_lanes.py::test_run_lanes_with_columns_keeps_the_last_state_and_the_"
            "columns', "
            "'tests/test_lanes.py::test_float32_arrays_are_refused_where_they_do_not_fit', "
            "'tests/test_lanes.py::test_streamed_rows_equal_the_rows_written_in_place"
            "[f32-quarter_car]', "
            "'tests/test_lanes.py::test_streamed_rows_equal_the_rows_written_in_place"
            "[f64-full_car]']))")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env)
    print(f"sanitizers: ASan+UBSan test run exit {done.returncode}")
    return done.returncode


def run_valgrind(folder: Path) -> int:
    xml = folder / "valgrind.xml"
    supp = [f"--suppressions={p}" for p in ("/usr/lib/valgrind/python3.supp",)
            if Path(p).is_file()]
    cmd = ["valgrind", "--leak-check=full", "--show-leak-kinds=definite",
           "--errors-for-leak-kinds=definite", "--xml=yes", f"--xml-file={xml}", *supp,
           sys.executable, "-c", DRIVE]
    # outside the checkout, so that the installed modelgen (with its built core) is imported
    done = subprocess.run(cmd, cwd=folder, env={**os.environ, "PYTHONMALLOC": "malloc"},
                          capture_output=True, text=True)
    if "drive done" not in done.stdout:
        print(done.stdout[-2000:], done.stderr[-2000:])
        return 1
    errors = ET.parse(xml).getroot().findall("error")
    ours = [e for e in errors if any(re.search(r"modelgen/_core\.|/_core\.cpython",
                                               (f.findtext("obj") or ""))
                                     for f in e.iter("frame"))]
    for e in ours:
        print("valgrind:", e.findtext("kind"), (e.findtext("what") or
                                               e.findtext("xwhat/text") or ""))
    print(f"sanitizers: valgrind {len(errors)} findings in all, {len(ours)} in modelgen's "
          "extension")
    return 1 if ours else 0


def main() -> int:
    for tool in ("gcc", "valgrind"):
        if shutil.which(tool) is None:
            print(f"sanitizers: {tool} is missing")
            return 1
    build = ROOT / "build" / "asan"
    module = build_asan(build)
    print(f"sanitizers: built {module}")
    status = run_asan(build)
    status |= run_valgrind(build)
    return 1 if status else 0


if __name__ == "__main__":
    sys.exit(main())
