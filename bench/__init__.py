"""MotionDB benchmarks (not tests): ``python -m bench`` runs them all, ``make bench`` too.

Each benchmark is a module with ``main(argv) -> int`` listed in :data:`BENCHMARKS`; it prints
its results and writes them under ``results/bench/`` (not committed). Nothing here imports
numpy at package import time, so ``bench.__main__`` can fix the BLAS thread count first.
"""

BENCHMARKS = (
    "ik", "site", "query", "analysis", "release", "video", "fuzz_c3d", "fuzz_metadata", "faults",
    "planning", "scale", "agreement", "contacts", "dynamics",
)
"""Benchmark modules of this package, run in this order by ``python -m bench``."""
