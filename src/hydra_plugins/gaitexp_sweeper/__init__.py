"""Hydra plugin shipped with gaitexp: ``hydra/sweeper=quick_check`` (see ``quick_check.py``)."""
