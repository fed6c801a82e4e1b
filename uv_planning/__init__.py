"""Mapping, A*, the dynamic window and the planner (paper section III.B)."""
