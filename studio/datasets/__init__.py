"""Real-scan object sets for development and benchmarks (optional extras)."""
