"""The job engine: one job's computation, from its composed config to traces, metrics and summary."""
