"""The trial data model: a Trial, its recording breaks, gait cycles, cycle profiles and label columns."""
