"""The benchmark: neurosmc's throughput, memory, logging and network-size measurements against its
peers, run as ``python -m benchmarks.benchmark`` from the repository root; its records in
``benchmarks/results/`` (committed), the tables the documentation quotes rendered from them."""
