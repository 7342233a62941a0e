"""Code generation: library code run on symbolic values, emitted as vectorised C++."""
