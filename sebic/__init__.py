"""sebic: symbolic modelling, trajectory optimisation and RL for a planar one-legged hopping robot."""

__version__ = "0.1.0"
