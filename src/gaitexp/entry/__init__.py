"""The ways in: the ``gaitexp`` and ``gaitexp-pipeline`` commands, smoother tuning, the Python API."""
