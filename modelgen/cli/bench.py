"""``modelgen bench SUITE ...``: the benchmark suites (see :mod:`modelgen.analysis.bench`)."""

from __future__ import annotations

import argparse
import importlib

from modelgen.analysis.bench import SUITES


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``bench`` with one sub-command per suite module (``modelgen.analysis.bench.<suite>``)."""
    parser = subparsers.add_parser(
        "bench", help="run a benchmark suite (accuracy, robustness, speed, ecu, batch)",
        description="Benchmark suites. Figures are ratios and metrics measured in one run.")
    suites = parser.add_subparsers(dest="suite", metavar="SUITE", required=True)
    for name in SUITES:
        try:
            module = importlib.import_module(f"modelgen.analysis.bench.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"modelgen.analysis.bench.{name}":
                raise
            continue
        module.register(suites)
