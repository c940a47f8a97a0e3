"""The figures of an exported package on the target: memory, stack, time, the golden test and
MISRA (what ``modelgen bench ecu`` and the package README report)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from modelgen.ecu import toolchain


def target_figures(package: Path, prefix: str) -> dict[str, Any]:
    """Flash, RAM, stack, instructions and cycles per step, and the golden test on QEMU; the
    MISRA report when cppcheck is installed. ToolError when the Arm tools are missing."""
    out: dict[str, Any] = {}
    out.update(toolchain.sizes(package, prefix))
    usage = toolchain.stack_usage(package, prefix)
    out["stack_usage_step_bytes"] = usage.get(f"{prefix}_step", {}).get("bytes")
    out["stack_usage_kind"] = usage.get(f"{prefix}_step", {}).get("kind")
    out.update(toolchain.bench_target(package, prefix))
    text = toolchain.test_qemu(package)
    out["golden_qemu"] = "PASS" if "golden: PASS" in text else "FAIL"
    if toolchain.available("cppcheck"):
        out["misra"] = toolchain.misra_report(package, prefix)
    return out
