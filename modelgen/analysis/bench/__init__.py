"""Benchmark suites behind ``modelgen bench``, one module each (accuracy, robustness, speed,
ecu, batch)."""

SUITES = ("accuracy", "robustness", "speed", "ecu", "batch")
