"""Export fitted trackers as dependency-free C, from the portable JSON of each fold's models (``engine/fold_models.py``, docs/export.md)."""
