"""Package data: the shipped baseline gait (and, later, the trained policy)."""
