"""Simulator throughput benchmark; the same as `arches bench` (see pipeline/bench.py)."""
import sys

from pipeline.bench import run_benchmarks

if __name__ == "__main__":
    sys.exit(run_benchmarks(quick="--quick" in sys.argv, only="sim"))
