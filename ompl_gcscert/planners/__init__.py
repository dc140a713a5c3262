"""Planners over region libraries: the reference GCS planners (GCS*, GCS relaxation + rounding)."""
