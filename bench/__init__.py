"""sebic benchmarks (``make bench``): ratios against references measured in the same run."""
