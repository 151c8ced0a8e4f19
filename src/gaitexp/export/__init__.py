"""Export fitted trackers: portable JSON of each fold's models and dependency-free C (docs/export.md)."""
