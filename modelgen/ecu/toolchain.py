"""Build, run and measure an exported package with the host compiler, the Arm cross-compiler,
QEMU and cppcheck (each found on PATH; a missing tool gives a ToolError naming the Debian
package that provides it).

Figures:

* flash and RAM: ``arm-none-eabi-size`` of the library object compiled with
  ``-ffunction-sections -fdata-sections`` (text + rodata; data + bss: 0, the state is the
  caller's) and of the linked example firmware (``--gc-sections``);
* stack: ``-fstack-usage`` of the step (its callees are inlined into it) and the high-water mark
  of a painted region during a run of the golden inputs on QEMU;
* instructions per step: QEMU run one instruction per translation block with an execution trace
  (``-singlestep -d exec,nochain``); the instructions between the markers around each step are
  counted (mean and maximum over the steps benchmarked);
* MISRA C:2012: cppcheck's addon over the library source, findings per rule.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from modelgen.errors import ModelgenError

QEMU_MACHINE = "mps2-an386"
TOOLS = {"cc": "gcc", "make": "make", "arm-none-eabi-gcc": "gcc-arm-none-eabi",
         "qemu-system-arm": "qemu-system-arm", "cppcheck": "cppcheck"}


class ToolError(ModelgenError):
    """A build tool is missing or failed."""


def require(tool: str) -> str:
    """The path of ``tool`` on PATH, else ToolError naming its Debian package."""
    found = shutil.which(tool)
    if found is None:
        raise ToolError(f"{tool} is not installed (Debian: apt-get install "
                        f"{TOOLS.get(tool, tool)})")
    return found


def available(*tools: str) -> bool:
    return all(shutil.which(t) is not None for t in tools)


def make(package: Path, *targets: str, env: dict[str, str] | None = None,
         timeout: float = 900) -> subprocess.CompletedProcess[str]:
    """``make -C package targets``; ToolError with the output's tail on failure."""
    require("make")
    cmd = ["make", "--no-print-directory", "-C", str(package), *targets]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})})
    if done.returncode != 0:
        tail = (done.stdout + done.stderr)[-3000:]
        raise ToolError(f"`{' '.join(cmd)}` failed (exit {done.returncode}):\n{tail}")
    return done


def host_golden(package: Path, prefix: str, inputs: np.ndarray, n_y: int, n_u: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run ``inputs`` (N, n_y + 1 float32: channels then speed) through the package built on
    the host (``tools/replay``): road (N, n_u), loads (N, n_u) float32 and status (N,)."""
    require("cc")
    make(package, "build/host/replay", env={"CC": os.environ.get("CC", "cc")})
    return replay(package / "build" / "host" / "replay", inputs, n_u)


def replay(binary: Path, inputs: np.ndarray, n_u: int
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run a built ``replay`` over ``inputs`` (N, n_y + 1)."""
    data = np.ascontiguousarray(inputs, dtype=np.float32).tobytes()
    done = subprocess.run([str(binary)], input=data, capture_output=True, timeout=600)
    if done.returncode != 0:
        raise ToolError(f"{binary} failed (exit {done.returncode}): {done.stderr[-500:]!r}")
    record = np.dtype([("road", np.float32, (n_u,)), ("loads", np.float32, (n_u,)),
                       ("status", np.uint32)])
    out = np.frombuffer(done.stdout, dtype=record)
    if len(out) != len(inputs):
        raise ToolError(f"{binary} returned {len(out)} records for {len(inputs)} inputs")
    return out["road"].copy(), out["loads"].copy(), out["status"].copy()


def run_qemu(elf: Path, extra: list[str] | None = None, timeout: float = 600
             ) -> subprocess.CompletedProcess[str]:
    """Run a bare-metal ELF on ``qemu-system-arm -M mps2-an386`` with semihosting."""
    require("qemu-system-arm")
    cmd = ["qemu-system-arm", "-M", QEMU_MACHINE, "-nographic", "-monitor", "none", "-serial",
           "none", "-semihosting-config", "enable=on,target=native", *(extra or []),
           "-kernel", str(elf)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def test_qemu(package: Path) -> str:
    """``make test-qemu``: the golden test on the emulated Cortex-M4F; its output (ToolError
    when an output differs)."""
    for tool in ("arm-none-eabi-gcc", "qemu-system-arm"):
        require(tool)
    done = make(package, "test-qemu")
    return done.stdout + done.stderr  # QEMU's semihosting console writes to stderr on a pipe


def sizes(package: Path, prefix: str) -> dict[str, int]:
    """Flash and RAM (bytes) of the library object and of the example firmware."""
    require("arm-none-eabi-gcc")
    make(package, f"build/arm/{prefix}.o", "build/arm/example.elf")
    out: dict[str, int] = {}
    for key, path in (("lib", f"build/arm/{prefix}.o"), ("example", "build/arm/example.elf")):
        done = subprocess.run(["arm-none-eabi-size", "-A", str(package / path)],
                              capture_output=True, text=True, check=True)
        flash = ram = 0
        for line in done.stdout.splitlines():
            parts = line.split()
            if len(parts) < 2 or not parts[1].isdigit():
                continue
            name, size = parts[0], int(parts[1])
            if name.startswith((".text", ".rodata", ".ARM.exidx", ".vectors")):
                flash += size
            elif name.startswith(".data"):
                flash += size
                ram += size
            elif name.startswith(".bss") or name == "COMMON":
                ram += size
        out[f"{key}_flash_bytes"], out[f"{key}_ram_bytes"] = flash, ram
    return out


def stack_usage(package: Path, prefix: str) -> dict[str, Any]:
    """-fstack-usage of the step and of init (bytes, and whether the compiler bounds them)."""
    path = package / "build" / "arm" / f"{prefix}.su"
    if not path.is_file():
        make(package, f"build/arm/{prefix}.o")
    if not path.is_file():  # gcc writes the .su next to the object, named after the source
        candidates = list((package / "build" / "arm").glob("*.su"))
        path = candidates[0] if candidates else path
    out: dict[str, Any] = {}
    for line in path.read_text().splitlines():
        where, size, kind = line.rsplit(None, 2) if len(line.split()) >= 3 else (line, "0", "")
        name = where.rsplit(":", 1)[-1]
        out[name] = {"bytes": int(size), "kind": kind}
    return out


def bench_target(package: Path, prefix: str, steps: int = 40, first: int = 100
                 ) -> dict[str, Any]:
    """Stack high-water mark and instructions per step on QEMU (module doc)."""
    for tool in ("arm-none-eabi-gcc", "qemu-system-arm", "arm-none-eabi-nm"):
        require(tool)
    extra = f"-DBENCH_STEPS={steps}U -DBENCH_FIRST={first}U"
    make(package, "build/arm/bench_step.elf", env={"BENCH_DEFS": extra})
    elf = package / "build" / "arm" / "bench_step.elf"
    nm = subprocess.run(["arm-none-eabi-nm", str(elf)], capture_output=True, text=True,
                        check=True).stdout
    marks = {}
    for line in nm.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[2] in ("mg_bench_begin", "mg_bench_end"):
            marks[parts[2]] = int(parts[0], 16) & ~1
    done = run_qemu(elf)
    if done.returncode != 0:
        raise ToolError(f"bench_step on QEMU failed (exit {done.returncode}): "
                        f"{done.stdout[-500:]}{done.stderr[-500:]}")
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "trace.log"
        traced = run_qemu(elf, ["-singlestep", "-d", "exec,nochain", "-D", str(log)])
        if traced.returncode != 0:
            raise ToolError(f"bench_step traced on QEMU failed (exit {traced.returncode})")
        steps = _count_between(log, marks["mg_bench_begin"], marks["mg_bench_end"])
    names = mnemonics(elf)
    counts = [len(p) for p in steps]
    cycles = [estimated_cycles(p, names) for p in steps]
    text = done.stdout + done.stderr  # QEMU's semihosting console writes to stderr on a pipe
    stack = re.search(r"stack bytes below main (\d+)", text)
    state = re.search(r"state bytes (\d+)", text)
    return {"instructions_per_step_mean": float(np.mean(counts)) if counts else float("nan"),
            "instructions_per_step_max": int(max(counts)) if counts else 0,
            "steps_counted": len(counts),
            "cycles_per_step_mean": float(np.mean(cycles)) if cycles else float("nan"),
            "cycles_per_step_max": int(max(cycles)) if cycles else 0,
            "cpu_percent_at_1khz_168mhz": float(np.max(cycles) * 1000.0 / CPU_HZ * 100.0)
            if cycles else float("nan"),
            "stack_painted_bytes": int(stack.group(1)) if stack else None,
            "state_bytes": int(state.group(1)) if state else None}


_TRACE = re.compile(r"Trace [^\[]*\[[0-9a-f]+/([0-9a-f]+)/")
#: Cortex-M4F cycles beyond one per instruction (ARM DDI 0439 and DDI 0403 timing): a
#: single-precision divide or square root 14, a load or store 2 (the first of a burst),
#: a taken branch 1 + pipeline refill (counted as 3 for every branch: an upper bound).
EXTRA_CYCLES = {"vdiv.f32": 13, "vsqrt.f32": 13, "vldr": 1, "vstr": 1, "ldr": 1, "str": 1,
                "ldrb": 1, "strb": 1, "b": 2, "bl": 2, "bx": 2}
#: The clock of the Cortex-M4F the CPU load is quoted for (an STM32F4-class ECU).
CPU_HZ = 168e6


def _count_between(log: Path, begin: int, end: int) -> list[list[int]]:
    """The PCs executed from the return of each mg_bench_begin to the entry of the next
    mg_bench_end (one trace line per instruction with -singlestep), per step."""
    steps: list[list[int]] = []
    inside, pcs = False, []
    with log.open() as fh:
        for line in fh:
            m = _TRACE.match(line)
            if m is None:
                continue
            pc = int(m.group(1), 16) & ~1
            if pc == begin:
                inside, pcs = True, []
                continue
            if pc == end and inside:
                steps.append(pcs[1:])  # the marker's own return (bx lr) is not the step's
                inside = False
                continue
            if inside:
                pcs.append(pc)
    return steps


def mnemonics(elf: Path) -> dict[int, str]:
    """Address -> mnemonic of every instruction in ``elf`` (arm-none-eabi-objdump)."""
    done = subprocess.run(["arm-none-eabi-objdump", "-d", "--no-show-raw-insn", str(elf)],
                          capture_output=True, text=True, check=True)
    out = {}
    for line in done.stdout.splitlines():
        m = re.match(r"\s*([0-9a-f]+):\s+(\S+)", line)
        if m:
            out[int(m.group(1), 16)] = m.group(2)
    return out


def estimated_cycles(pcs: list[int], names: dict[int, str]) -> int:
    """Cycles of one step on a Cortex-M4F with zero-wait-state memory (:data:`EXTRA_CYCLES`)."""
    total = 0
    for pc in pcs:
        name = names.get(pc, "")
        base = re.sub(r"(eq|ne|cs|cc|mi|pl|vs|vc|hi|ls|ge|lt|gt|le)?(\.[nw])?$", "", name) \
            if name.startswith("b") else name.split(".w")[0]
        total += 1 + EXTRA_CYCLES.get(name, EXTRA_CYCLES.get(base, 0))
    return total


def misra_report(package: Path, prefix: str) -> dict[str, Any]:
    """cppcheck's MISRA C:2012 findings over the library source: per rule, with locations."""
    require("cppcheck")
    src = package / "src" / f"{prefix}.c"
    cmd = ["cppcheck", "--addon=misra", "--std=c99", "--quiet", "--inline-suppr",
           f"-I{package / 'include'}", f"-I{package / 'src'}",
           "--template={file}:{line}:{id}", str(src)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    rules: Counter[str] = Counter()
    where: dict[str, list[str]] = {}
    for line in (done.stderr + done.stdout).splitlines():
        m = re.match(r"(.+):(\d+):misra-c2012-([\d.]+)$", line.strip())
        if m:
            rules[m.group(3)] += 1
            where.setdefault(m.group(3), []).append(f"{Path(m.group(1)).name}:{m.group(2)}")
    version = subprocess.run(["cppcheck", "--version"], capture_output=True, text=True).stdout
    return {"version": version.strip().removeprefix("Cppcheck ").strip(),
            "total": sum(rules.values()),
            "per_rule": dict(sorted(rules.items(), key=lambda kv: _rule_key(kv[0]))),
            "locations": where}


def _rule_key(rule: str) -> tuple[int, ...]:
    return tuple(int(p) for p in rule.split("."))
