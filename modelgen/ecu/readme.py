"""The README of an exported package: API, units, calling sequence, figures, MISRA report,
licence notice."""

from __future__ import annotations

from typing import Any

#: Why each MISRA C:2012 rule the exported files still break is accepted (a deviation record
#: per rule; a rule without one is listed as "not reviewed").
DEVIATIONS = {
    "2.5": "Advisory. The header's index, unit and status macros are the API for the caller's "
           "code; the library itself does not use every one.",
    "8.7": "Advisory. The static helpers are file-local already; the reported objects are the "
           "two API functions, external by design.",
    "8.9": "Advisory. Tables are defined at block scope where used; a report here is a table "
           "shared by two functions.",
    "10.4": "Required. A comparison of a loop index with a size macro of another essential "
            "type; both are unsigned and small, no conversion changes a value.",
    "10.8": "Required. A composite expression cast to a wider type in the bit-level float "
            "helpers; the value range is bounded by the preceding tests.",
    "12.1": "Advisory. cppcheck asks for parentheses around the operands of the conditional "
            "operator in the generated straight-line code; precedence there is unambiguous.",
    "15.5": "Advisory. The step returns early when a sample is rejected (a non-finite input), "
            "which keeps the rejection path short and obvious.",
    "17.8": "Advisory. A parameter is reassigned in a float helper; the original value is not "
            "needed afterwards.",
    "19.2": "Advisory. mg_math.h reads a float's bits through a union (the type-punning C99 "
            "defines, instead of memcpy between pointers to different types, rule 21.15).",
    "21.15": "Required. memcpy between a float and a uint32_t of the same size (the bit "
             "pattern of a float).",
}


def _misra_section(misra: dict[str, Any] | None) -> str:
    if not misra:
        return ("cppcheck was not installed when this package was exported: run `make misra` "
                "(cppcheck's MISRA C:2012 addon) for the report.\n")
    lines = [f"cppcheck {misra.get('version', '')} `--addon=misra` over `src/` (the header "
             "and mg_math.h included): "
             f"**{misra['total']} findings**.\n", "| rule | findings | deviation |",
             "|---|---|---|"]
    for rule, count in misra["per_rule"].items():
        lines.append(f"| {rule} | {count} | {DEVIATIONS.get(rule, 'not reviewed')} |")
    return "\n".join(lines) + "\n"


def _figures_section(figures: dict[str, Any] | None, rate_hz: float) -> str:
    if not figures:
        return ("Not measured at export (arm-none-eabi-gcc or qemu-system-arm missing): run "
                "`modelgen bench ecu` or `make size`.\n")
    f = figures
    return (
        "Measured at export with arm-none-eabi-gcc (Cortex-M4F, hard float, -O2, "
        "-ffunction-sections -fdata-sections) on QEMU's mps2-an386:\n\n"
        "| figure | value |\n|---|---|\n"
        f"| flash of the library object (text + rodata) | {f['lib_flash_bytes']} B |\n"
        f"| static RAM of the library (data + bss) | {f['lib_ram_bytes']} B |\n"
        f"| the caller's state struct | {f['state_bytes']} B |\n"
        f"| stack of the step (-fstack-usage, {f['stack_usage_kind']}) | "
        f"{f['stack_usage_step_bytes']} B |\n"
        f"| stack below main in a run of the golden inputs (painted) | "
        f"{f['stack_painted_bytes']} B |\n"
        f"| instructions per step (mean / max over {f['steps_counted']} steps, QEMU trace) | "
        f"{f['instructions_per_step_mean']:.0f} / {f['instructions_per_step_max']} |\n"
        f"| estimated cycles per step (mean / max) | {f['cycles_per_step_mean']:.0f} / "
        f"{f['cycles_per_step_max']} |\n"
        f"| CPU load of a 168 MHz Cortex-M4F at {rate_hz:g} Hz (worst step) | "
        f"{f['cpu_percent_at_1khz_168mhz'] * rate_hz / 1000.0:.2f} % |\n"
        f"| golden test on QEMU | {f['golden_qemu']} |\n\n"
        "The maximum includes the samples that renew the coefficients (a speed change of "
        "SPEED_QUANTUM). Cycles: one per instruction, plus 13 per divide and square root, 1 per "
        "load or store and 2 per branch (Cortex-M4 timing, zero-wait-state memory: flash wait "
        "states add to it).\n")


def readme(manifest: dict[str, Any], spec: Any, figures: dict[str, Any] | None,
           notice_text: str) -> str:
    """The README.md text."""
    P, M = spec.prefix, spec.macro
    channels = "\n".join(f"| {k} | `{M}_Y_{name.upper()}` | {unit} | {what} |"
                         for k, (name, unit, what) in enumerate(spec.channels))
    inputs = ", ".join(f"`{M}_U_{n.upper()}`" for n in spec.inputs)
    lo, hi = manifest["speed_range_kmh"]
    pre = ("none: the channels are the coordinates." if manifest["direct"] else
           "y = G b (the offline plan's weighted least squares), the accelerations integrated "
           "twice causally (trapezoid, 2nd-order state-variable high-pass at "
           f"{manifest['highpass_hz']:.4g} Hz, trapezoid, the same high-pass)."
           if manifest["highpass_hz"] else "y = G b (weighted least squares of the channels).")
    golden = manifest["golden"]
    return f"""<!--
{notice_text}
-->
# {P}: the {spec.method} observer of {spec.vehicle} for a controller

A self-contained C99 package: the road height under each tyre and the vertical tyre loads from
the vehicle's sensors, one call per sample, {manifest['rate_hz']:g} Hz. It needs a C compiler
and nothing else (no libm call but `sqrtf` and `fabsf`, no malloc, no double, no errno).

## Calling sequence

```c
#include "{P}.h"
static {P}_state st;              /* static storage: {M}_NX states, schedule, filters */
{P}_init(&st);                    /* once, or to restart */
for (;;) {{                            /* every {1e3 / manifest['rate_hz']:g} ms */
    uint32_t status = {P}_step(&st, y, speed_mps, road, loads);
}}
```

* `y[{M}_NY]`: the channels below, SI units; `speed_mps`: forward speed (m/s);
* `road[{M}_NU]` (m, positive up, relative to the start) and `loads[{M}_NU]` (N, vertical
  tyre force, 0 when the tyre has left the road), in the order {inputs};
* `status`: `{M}_OK` or bits `SPEED_CLAMPED` (outside {lo:g}-{hi:g} km/h: the nearest end's
  gains), `INPUT_REJECTED` (the speed is NaN or infinite, or a channel is missing before the
  first complete sample: the sample is skipped, the outputs repeat), `SLIDING_LOST`
  (|y - q_hat| above {M}_RESIDUAL_BOUND: a road event beyond the gains' design; the estimate
  is unreliable until the bit clears), `RESTARTED` (the state became non-finite: the observer
  restarts from the next sample), `BRIDGED` (a channel is missing: NaN, infinite, or its flag
  0 in `{P}_step_masked(&st, y, ok, speed_mps, road, loads)`; the coordinates it feeds take
  the observer's own prediction, a missing accelerometer is integrated as 0; a gap longer than
  {M}_MAX_GAP_SAMPLES samples restarts the observer after it), `SETTLING` (after a gap or
  such a restart, while the observer re-enters its sliding mode). The estimate of a sample is
  valid when `(status & {M}_STATUS_NOT_VALID) == 0`.

| index | macro | unit | channel |
|---|---|---|---|
{channels}

The vehicle's parameters (set `{manifest['params']}`) and the sample time are baked in; the
gains follow the speed through a schedule designed at {len(manifest['schedule']['speeds_mps'])}
speeds from {lo:g} to {hi:g} km/h (linear between nodes; the coefficients are renewed when the
speed moves by {M}_SPEED_QUANTUM_MPS). Causal preprocessing: {pre}
`modelgen estimate --causal` runs the same pipeline in Python.

## Build and test

```sh
make test-host    # the golden test natively: exit 0 when every output matches test/golden.h
make test-qemu    # the same test on qemu-system-arm -M mps2-an386 (Cortex-M4F), semihosting
make arm size     # the library object and firmware for the Cortex-M4F, their sizes
make misra        # cppcheck's MISRA C:2012 addon
```

Flags: `-std=c99 -O2 -fno-math-errno -ffp-contract=off` (no fused multiply-add: the host build
then predicts the target's bits), `-mcpu=cortex-m4 -mthumb -mfloat-abi=hard
-mfpu=fpv4-sp-d16` on the target. `test/golden.h` holds {golden['samples']} samples of the
scenario `{golden['scenario']}` (from sample {golden['first_sample']}, a plate included when
the scenario has one, the speed wobbled by 0.3 m/s so the schedule renews) and the outputs of
this package built and run on the host; the target must give the same bits.
`tools/replay.c` runs a recording through the step on a host; `example/main.c` is a firmware
loop paced by SysTick.

## Memory and time

{_figures_section(figures, manifest['rate_hz'])}
## MISRA C:2012

{_misra_section(figures.get('misra') if figures else None)}
## Licence

{notice_text}
"""
