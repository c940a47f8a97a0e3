"""Benchmark suites behind ``modelgen bench``: one module per suite (accuracy, speed, ecu)."""

SUITES = ("accuracy", "speed", "ecu")
