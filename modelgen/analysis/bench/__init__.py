"""Benchmark suites behind ``modelgen bench``, one module each (accuracy, speed, ecu, batch)."""

SUITES = ("accuracy", "speed", "ecu", "batch")
