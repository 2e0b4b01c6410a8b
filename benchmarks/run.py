"""Run benchmark groups by name: `python benchmarks/run.py taps accuracy [--quick]`.

The same as `arches bench --only GROUP ...` (pipeline/bench.py lists the groups and what
each measures; the long ones live in pipeline/bench_*.py).
"""
import sys

from pipeline.bench import GROUPS, run_benchmarks

if __name__ == "__main__":
    groups = [a for a in sys.argv[1:] if a != "--quick"]
    unknown = sorted(set(groups) - set(GROUPS))
    if unknown:
        sys.exit(f"unknown benchmark group {unknown[0]!r} (known: {', '.join(GROUPS)})")
    sys.exit(run_benchmarks(quick="--quick" in sys.argv, only=groups or None))
