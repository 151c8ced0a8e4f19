"""Evaluation: metrics and protocols (which cycles fit, which are scored)."""
