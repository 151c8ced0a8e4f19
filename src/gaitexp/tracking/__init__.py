"""Tracking: what a job leaves behind, its folder and its MLflow run (SQLite store by default), and the multirun parent-run callback."""
