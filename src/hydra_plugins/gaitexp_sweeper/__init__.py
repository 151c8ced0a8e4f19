"""Hydra plugin shipped with gaitexp: ``hydra/sweeper=cached_basic`` (the default) and
``hydra/sweeper=quick_check`` (see ``cached_basic.py``)."""
