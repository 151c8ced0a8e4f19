"""Hyperparameter tuning by subject-wise cross-validation."""
