"""Compile generated C into a Python extension module with the system C compiler.

The same extension source as the built-in core (``cext/modelgen_core.c``, shipped inside the
package as ``modelgen/_cext``) is compiled with a vehicle's generated files and registry, under
its own module name (``-DMG_MODULE_NAME``). Compiler, flags and the extension suffix come from
the running Python (``sysconfig``: ``CC``, ``CFLAGS``, ``CCSHARED``, ``LDSHARED``,
``EXT_SUFFIX``), the optimization flags from ``cext/flags.txt``, the file setup.py reads too,
so a user's core is compiled exactly as the built-in one. Files compile in parallel.
"""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
import sysconfig
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from modelgen.codegen.sources import PACKAGE_DIR
from modelgen.errors import SpecError

EXTENSION_SOURCE = "modelgen_core.c"


def cext_dir() -> Path:
    """The extension's C sources: shipped in the package, or the checkout's ``cext/``."""
    for folder in (PACKAGE_DIR / "_cext", PACKAGE_DIR.parent / "cext"):
        if (folder / EXTENSION_SOURCE).is_file():
            return folder
    raise SpecError(f"the extension's C sources ({EXTENSION_SOURCE}) are not installed with "
                    f"modelgen ({PACKAGE_DIR / '_cext'}); reinstall modelgen")


def optimization_flags() -> list[str]:
    """The optimization flags of every core (``cext/flags.txt``)."""
    return (cext_dir() / "flags.txt").read_text(encoding="utf-8").split()


def compiler() -> list[str]:
    """The C compiler command: ``$CC``, else Python's, else ``cc`` or ``gcc`` (SpecError when
    none is found)."""
    for candidate in (os.environ.get("CC"), sysconfig.get_config_var("CC"), "cc", "gcc"):
        if not candidate:
            continue
        words = shlex.split(candidate)
        if shutil.which(words[0]):
            return words
    raise SpecError("no C compiler found (looked for $CC, Python's CC, cc and gcc); install "
                    "one (e.g. `apt install gcc`) to build a vehicle")


def compile_flags() -> list[str]:
    """Python's CFLAGS and CCSHARED, then the cores' optimization flags."""
    base = shlex.split(sysconfig.get_config_var("CFLAGS") or "")
    return base + shlex.split(sysconfig.get_config_var("CCSHARED") or "-fPIC") + \
        optimization_flags()


def extension_suffix() -> str:
    """The file suffix of the running Python's extension modules (``.cpython-311-...so``)."""
    return str(sysconfig.get_config_var("EXT_SUFFIX") or ".so")


def _run(cmd: list[str], what: str) -> None:
    try:
        result = subprocess.run(cmd, capture_output=True, text=True, check=False)
    except OSError as exc:
        raise SpecError(f"{what}: cannot run the C compiler {cmd[0]!r}: {exc}") from None
    if result.returncode != 0:
        lines = [ln for ln in (result.stderr or result.stdout).splitlines() if ln.strip()]
        first = next((ln for ln in lines if "error" in ln.lower()), lines[0] if lines else "")
        raise SpecError(f"{what}: the C compiler failed (exit {result.returncode}): {first}")


def compile_extension(module_name: str, sources: list[Path], include: Path, out_dir: Path,
                      jobs: int | None = None, extra_flags: tuple[str, ...] = ()) -> Path:
    """Compile ``sources`` with the extension source into ``<out_dir>/<module_name><suffix>``.

    Parameters
    ----------
    module_name : str
        The extension module's name (its ``PyInit_`` symbol).
    sources : list of Path
        The generated ``.c`` files (with their registry).
    include : Path
        The folder of the generated headers.
    out_dir : Path
        Where the objects and the module are written.
    jobs : int, optional
        Parallel compiler processes (default: the machine's cores).
    extra_flags : tuple of str
        Added to every compile and the link (e.g. ``-fsanitize=address``: the sanitizer
        build of the tests).

    Raises
    ------
    SpecError
        A missing compiler, or the first error the compiler reports.
    """
    cc, flags, cext = compiler(), compile_flags(), cext_dir()
    py_include = sysconfig.get_paths()["include"]
    includes = [f"-I{cext}", f"-I{include}", f"-I{py_include}"]
    objects = []
    commands = []
    for src in [cext / EXTENSION_SOURCE, *sources]:
        obj = out_dir / f"{src.stem}.o"
        define = [f"-DMG_MODULE_NAME={module_name}"] if src.name == EXTENSION_SOURCE else []
        commands.append(([*cc, *flags, *extra_flags, *define, *includes, "-c", str(src), "-o",
                          str(obj)],
                         f"compiling {src.name}"))
        objects.append(obj)
    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        for future in [pool.submit(_run, cmd, what) for cmd, what in commands]:
            future.result()
    target = out_dir / f"{module_name}{extension_suffix()}"
    ldshared = shlex.split(sysconfig.get_config_var("LDSHARED") or f"{cc[0]} -shared")
    if not shutil.which(ldshared[0]):
        ldshared = [*cc, "-shared"]
    _run([*ldshared, *extra_flags, *map(str, objects), "-o", str(target), "-lm"],
         f"linking {target.name}")
    return target
