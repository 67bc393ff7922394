"""Test-session settings: one torch thread per pytest worker (make test runs two workers on two cores;
torch's default of one thread per core oversubscribes them, making the small networks ~50x slower)."""

from __future__ import annotations

import torch

torch.set_num_threads(1)
