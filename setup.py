"""Build the compiled core: cext/ (hand-written) + generated/ (from `modelgen generate`).

Metadata lives in pyproject.toml; this file only lists the extension's sources, which a glob
must find (the generated tree changes with the vehicles and observers), and ships the
extension's own C sources inside the package (``modelgen/_cext``), from which `modelgen build`
compiles a user's vehicle into a core of its own. Building needs only a C compiler: neither
CasADi nor SymPy.
"""

import os
import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
from setuptools.command.build_py import build_py

ROOT = Path(__file__).parent
CEXT = ROOT / "cext"
sources = sorted(str(p.relative_to(ROOT)) for p in CEXT.glob("*.c"))
sources += sorted(str(p.relative_to(ROOT)) for p in (ROOT / "generated").rglob("*.c"))
# -O2 plus no errno from math functions (lets sqrt inline); no -ffast-math, which would change
# results and break the bit-for-bit comparisons. One list, read by `modelgen build` too.
FLAGS = (CEXT / "flags.txt").read_text(encoding="utf-8").split()


class BuildPyWithCext(build_py):
    """Also copy cext/ (and benchmarks/c_loop.c) into the built package as modelgen/_cext."""

    def run(self) -> None:
        super().run()
        target = Path(self.build_lib) / "modelgen" / "_cext"
        target.mkdir(parents=True, exist_ok=True)
        for path in CEXT.iterdir():
            if path.suffix in (".c", ".h", ".txt"):
                shutil.copy2(path, target / path.name)
        # the C loop `modelgen bench speed` compares the extension with, wherever installed
        shutil.copy2(ROOT / "benchmarks" / "c_loop.c", target / "c_loop.c")


class ParallelBuildExt(build_ext):
    """Compile the extension's sources in parallel, one compiler per core (setuptools runs one
    at a time within an extension; the SIMD lanes files take seconds each)."""

    def build_extensions(self) -> None:
        compiler = self.compiler

        def compile_all(sources, output_dir=None, macros=None, include_dirs=None, debug=0,
                        extra_preargs=None, extra_postargs=None, depends=None):
            macros, objects, extra, pp_opts, build = compiler._setup_compile(
                output_dir, macros, include_dirs, sources, depends, extra_postargs)
            cc_args = compiler._get_cc_args(pp_opts, debug, extra_preargs)
            todo = [obj for obj in objects if obj in build]
            with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
                for done in [pool.submit(compiler._compile, obj, *build[obj], cc_args, extra,
                                         pp_opts) for obj in todo]:
                    done.result()
            return objects

        compiler.compile = compile_all
        super().build_extensions()


setup(
    cmdclass={"build_py": BuildPyWithCext, "build_ext": ParallelBuildExt},
    ext_modules=[
        Extension(
            "modelgen._core",
            sources=sources,
            include_dirs=["cext"],
            extra_compile_args=FLAGS,
        )
    ],
)
