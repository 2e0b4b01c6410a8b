"""Rerun benchmark: seconds to convert 100- and 1000-tap logs, .rrd size per tap (see pipeline/bench.py)."""
import sys

from pipeline.bench import run_benchmarks

if __name__ == "__main__":
    sys.exit(run_benchmarks(quick="--quick" in sys.argv, only="view"))
