"""Tooling for the project's documentation (not installed): the pages as text, for the benchmark's
generated tables and for the tests that run what the pages print."""
