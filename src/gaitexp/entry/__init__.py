"""The ways in: the ``gaitexp`` command, smoother tuning, the Python API (``gaitexp-pipeline`` is ``pipelines/cli.py``)."""
