"""ECU export: a standalone C99 package of one observer for an automotive controller.

``modelgen export`` writes it (:mod:`modelgen.ecu.package`): the observer's core as plain C
emitted from its CasADi expression graph (:mod:`modelgen.codegen.ecu_core`,
:mod:`modelgen.codegen.emit_c`), the gain schedule over a speed range
(:mod:`modelgen.ecu.schedule`), the causal preprocessing of the sensor suite
(:mod:`modelgen.ecu.causal`, mirrored in Python for ``modelgen estimate --causal``,
:mod:`modelgen.ecu.mirror`), a Makefile for the host and a Cortex-M4F, an example firmware
loop, a golden test and a README with the memory, timing and MISRA figures
(:mod:`modelgen.ecu.toolchain`, :mod:`modelgen.ecu.measure`).
"""
