"""Tapping benchmark: taps per hour on 1 and 2 workers, steps per tap, paper preset projection."""
import sys

from pipeline.bench import run_benchmarks

if __name__ == "__main__":
    sys.exit(run_benchmarks(quick="--quick" in sys.argv, only="taps"))
