"""Benchmark suites behind ``modelgen bench``, one module each (accuracy, robustness,
identification, speed, ecu, batch)."""

SUITES = ("accuracy", "robustness", "identification", "speed", "ecu", "batch")
