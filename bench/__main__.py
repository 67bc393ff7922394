"""Run every benchmark: ``python -m bench [name ...]``."""

from __future__ import annotations

import sys

from bench import (
    collocated_branch,
    constrained,
    full_training,
    lookahead,
    mpc,
    optimiser,
    passive,
    rollout,
    speed_family,
    speed_policy,
    stride_throughput,
    training,
)

BENCHMARKS = {
    "strides": stride_throughput.main,
    "rollout": rollout.main,
    "optimiser": optimiser.main,
    "collocated_branch": collocated_branch.main,
    "constrained": constrained.main,
    "speed_family": speed_family.main,
    "passive": passive.main,
    "training": training.main,
    "full_training": full_training.main,
    "mpc": mpc.main,
    "lookahead": lookahead.main,
    "speed_policy": speed_policy.main,
}


def main(argv: list[str]) -> int:
    names = argv or list(BENCHMARKS)
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        print(f"unknown benchmark(s) {unknown}; known: {list(BENCHMARKS)}", file=sys.stderr)
        return 2
    for name in names:
        BENCHMARKS[name]()
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
