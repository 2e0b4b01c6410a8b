"""Logging benchmark: cost of every topic, events and bytes per tap, replay speed (see pipeline/bench.py)."""
import sys

from pipeline.bench import run_benchmarks

if __name__ == "__main__":
    sys.exit(run_benchmarks(quick="--quick" in sys.argv, only="log"))
