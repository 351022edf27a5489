"""Plain Python/NumPy reference implementations: the oracle of tests and benchmarks."""
