"""One robustness study from several of the same gait: controllers run apart, compared side by side.

A controller added later (the push observer, say) is run by itself (``sebic robustness
--controllers observer``) rather than re-running every other controller. :func:`merge_studies`
joins such studies when they measured the same thing: the same profile, gait, protocol, body
weight and variant, and, where both ran the pulse sweep, the same grid. Controllers keep their
order (the first study's first) and must not repeat; cases, sweep cases and limits are those of
each study, unchanged. A study without the sweep (``--cases-only``) joins only studies without it,
so that a merged sweep never lacks a controller its cases hold.
"""

from __future__ import annotations

from sebic.analysis.robustness.results import PulseSweep, RobustnessResults


def merge_studies(*studies: RobustnessResults) -> RobustnessResults:
    """The studies as one (module docstring); ``ValueError`` naming what differs."""
    if not studies:
        raise ValueError("merge_studies: no studies given")
    for s in studies:
        if not isinstance(s, RobustnessResults):
            raise ValueError(f"merge_studies: expected RobustnessResults, got {type(s).__name__}")
    first = studies[0]
    for s in studies[1:]:
        for name in ("profile", "gait", "protocol", "body_weight", "quick"):
            ours, theirs = getattr(first, name), getattr(s, name)
            if theirs != ours:
                raise ValueError(f"merge_studies: the studies differ in {name} ({ours!r} against {theirs!r})")
        if (s.sweep is None) != (first.sweep is None):
            raise ValueError("merge_studies: one study ran the pulse sweep and another did not")
        if s.sweep is not None and s.sweep.grid != first.sweep.grid:
            raise ValueError("merge_studies: the studies swept different pulse grids")
    controllers = tuple(c for s in studies for c in s.controllers)
    repeated = sorted({c for c in controllers if controllers.count(c) > 1})
    if repeated:
        raise ValueError(f"merge_studies: controllers in more than one study: {repeated}")
    sweep = None
    if first.sweep is not None:
        sweeps = [s.sweep for s in studies]
        sweep = PulseSweep(
            first.sweep.grid,
            first.sweep.protocol,
            first.sweep.body_weight,
            tuple(c for w in sweeps for c in w.controllers),
            tuple(c for w in sweeps for c in w.cases),
            sum(w.wall_time for w in sweeps),
        )
    timings: dict[str, float] = {}
    for s in studies:
        for key, value in s.timings.items():
            timings[key] = timings.get(key, 0.0) + value
    return RobustnessResults(
        protocol=first.protocol,
        body_weight=first.body_weight,
        controllers=controllers,
        cases=tuple(c for s in studies for c in s.cases),
        sweep=sweep,
        limits=tuple(lim for s in studies for lim in s.limits),
        quick=first.quick,
        timings=timings,
        profile=first.profile,
        gait=first.gait,
    )


__all__ = ["merge_studies"]
