"""Analysis: accuracy against the truth, figures, the HTML report and the benchmarks."""
