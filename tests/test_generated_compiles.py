"""The committed generated C compiles cleanly on its own, as firmware would build it.

Every ``.c`` of ``generated/`` is compiled with ``gcc -std=c99 -pedantic -Wall -Wextra -Werror``
at the cores' optimization flags (cext/flags.txt, which setup.py reads), each observer together
with its header (the header first, so its prototypes must match the definitions); the float
variants also with ``-Werror=double-promotion``. All objects then link into one shared library
(no duplicate symbols across files). Without optimization, ``nm -u`` of every float object must
list no double-precision math function (only the ``f`` versions), and the float sources must
carry no unsuffixed (double) floating literal.

All ~110 files take about 25 s on 2 cores, compiled in parallel: no subset needed. Skipped
without a C compiler, except under CI=true, where that is a failure.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from modelgen.codegen.render import FLOAT_FUNCTIONS
from modelgen.model.library import VEHICLES

ROOT = Path(__file__).resolve().parents[1]
GENERATED = ROOT / "generated"
CEXT = ROOT / "cext"
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]
BUILD = [*(CEXT / "flags.txt").read_text(encoding="utf-8").split(), "-fPIC"]
FLOAT_ONLY = ["-Wdouble-promotion", "-Werror=double-promotion"]


@pytest.fixture(scope="module")
def cc():
    compiler = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")
    if compiler is None:
        if os.environ.get("CI") == "true":
            pytest.fail("no C compiler found (CI=true: the generated C must be compiled)")
        pytest.skip("no C compiler (gcc or cc) on PATH")
    return compiler


def sources() -> list[Path]:
    return sorted(GENERATED.rglob("*.c"))


def _compile(cc: str, source: Path, obj: Path, flags: list[str]) -> tuple[Path, str]:
    header = source.with_suffix(".h")
    if header.exists():  # the header first: its prototypes must agree with the definitions
        unit = obj.with_suffix(".unit.c")
        unit.write_text(f'#include "{header}"\n#include "{source}"\n', encoding="utf-8")
    else:
        unit = source
    done = subprocess.run([cc, *flags, "-I", str(CEXT), "-c", str(unit), "-o", str(obj)],
                          capture_output=True, text=True)
    return obj, (done.stderr if done.returncode else "")


def compile_all(cc: str, jobs: list[tuple[Path, Path, list[str]]]) -> dict[Path, str]:
    workers = max(1, os.cpu_count() or 1)
    with ThreadPoolExecutor(workers) as pool:
        results = pool.map(lambda job: _compile(cc, *job), jobs)
    return dict(results)


@pytest.fixture(scope="module")
def objects(cc, tmp_path_factory):
    """Every generated .c compiled strictly at the build's flags: {source: object}."""
    out = tmp_path_factory.mktemp("objects")
    jobs = []
    for i, source in enumerate(sources()):
        single = source.stem.removesuffix("_lanes").endswith("_f32")
        flags = STRICT + BUILD + (FLOAT_ONLY if single else [])
        jobs.append((source, out / f"{i:03d}_{source.stem}.o", flags))
    errors = compile_all(cc, jobs)
    failed = {src: errors[obj] for src, obj, _ in jobs if errors[obj]}
    assert not failed, "\n".join(f"{src.relative_to(ROOT)}:\n{msg}"
                                 for src, msg in list(failed.items())[:5])
    return {src: obj for src, obj, _ in jobs}


def test_the_tree_is_complete():
    stems = {p.stem for p in sources()}
    assert "registry" in stems
    for vehicle in VEHICLES:
        assert f"{vehicle}_model" in stems
        # another vehicle whose name extends this one's (full_car_7dof of full_car)
        longer = [f"{v}_" for v in VEHICLES if v != vehicle and v.startswith(f"{vehicle}_")]
        observers = [s for s in stems if s.startswith(f"{vehicle}_") and
                     s.split("_")[-1] in ("explicit", "implicit", "f32", "baked")
                     and not any(s.startswith(prefix) for prefix in longer)]
        assert len(observers) == 4 * 2 * 3, (vehicle, sorted(observers))


def test_every_file_compiles_with_pedantic_warnings_as_errors(objects):
    assert len(objects) == len(sources()) and all(o.exists() for o in objects.values())


def test_objects_link_into_one_library(cc, objects, tmp_path):
    lib = tmp_path / "libgenerated.so"
    done = subprocess.run([cc, "-shared", "-o", str(lib), *map(str, objects.values()), "-lm"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[:3000]


DOUBLE_MATH = set(FLOAT_FUNCTIONS) | {"exp2", "log2", "log10", "expm1", "log1p", "hypot",
                                      "round", "trunc", "copysign", "fma"}


def _undefined(obj: Path) -> set[str]:
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("nm not available")
    done = subprocess.run([nm, "-u", str(obj)], capture_output=True, text=True, check=True)
    return {line.split()[-1].split("@")[0] for line in done.stdout.splitlines() if line.strip()}


def test_float_objects_call_no_double_math(cc, tmp_path):
    """-O0 keeps every math call a call (no inlining), so nm sees them all."""
    floats = [s for s in sources() if s.stem.endswith("_f32")]
    doubles = [s for s in sources() if s.stem.endswith("_implicit")][:2]
    jobs = [(s, tmp_path / f"{s.stem}.o", ["-std=c99", "-O0"]) for s in floats + doubles]
    errors = compile_all(cc, jobs)
    assert not any(errors.values())
    for source, obj, _ in jobs:
        undefined = _undefined(obj)
        if source in doubles:  # the check can see double math where there is some
            assert undefined & DOUBLE_MATH, (source.name, sorted(undefined))
            continue
        assert not undefined & DOUBLE_MATH, (
            f"{source.name} calls double math: {sorted(undefined & DOUBLE_MATH)}")
        assert undefined & {f + "f" for f in DOUBLE_MATH}, sorted(undefined)


LITERAL = re.compile(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?|"
                     r"\d+[eE][+-]?\d+)(?![\w.])")


def test_float_sources_have_no_double_literals():
    for source in (s for s in sources() if s.stem.endswith("_f32")):
        code = re.sub(r"/\*.*?\*/", "", source.read_text(encoding="utf-8"), flags=re.S)
        code = re.sub(r"^\s*#.*$", "", code, flags=re.M)  # preprocessor lines
        found = LITERAL.findall(code)
        assert not found, f"{source.name}: double literals {found[:5]}"
        assert "double" not in code, f"{source.name} mentions double"
