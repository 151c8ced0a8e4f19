"""Tracking: MLflow runs (SQLite store by default) and the multirun parent-run callback."""
