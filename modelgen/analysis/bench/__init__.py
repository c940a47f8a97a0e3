"""Benchmark suites behind ``modelgen bench``: one module per suite (accuracy, speed)."""

SUITES = ("accuracy", "speed")
