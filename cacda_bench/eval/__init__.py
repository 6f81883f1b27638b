"""Evaluation: metrics (one module for every method), trial runner, CLI, tables and figures."""
