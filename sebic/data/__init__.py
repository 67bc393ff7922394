"""Package data: the shipped baseline and co-designed gaits, the passive-design sweep, the gait survey,
and the trained policy (``policy.pt`` with ``policy.json``) with its training logs."""
