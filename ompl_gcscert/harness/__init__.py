"""Harness layer: benchmarks in OMPL's Benchmark, the Planner Arena database, the paper's experiments."""
