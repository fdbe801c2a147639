"""Simulation side of drake-lipm: diagrams, scenarios, metrics, writers, the CLI and the benchmark."""
