"""The hand-over (paper Domain IV; placeholder docstring)."""
