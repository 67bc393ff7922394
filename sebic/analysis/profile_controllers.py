"""The controllers of a study on one profile, by name: the registry's, plus the profile's own policies.

The control layer's registry (:func:`sebic.control.resolve`) knows ``open-loop``, ``lqr``, ``mpc``,
``rl`` (the ``paper`` profile's policy) and ``PATH.pt``. A study runs on a profile, so here
``rl`` and ``rl-push`` name that profile's shipped policies (:data:`sebic.profiles.SHIPPED_POLICIES`:
the paper-faithful one and the one trained on with the push stage, named ``RL`` and ``RL+push``).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from sebic import profiles
from sebic.control import resolve
from sebic.control.controllers import StrideController
from sebic.optim import Gait

#: Display names of the profile's shipped policies (the controller's ``name``).
POLICY_LABELS: dict[str, str] = {"rl": "RL", "rl-push": "RL+push", "rl-speed": "RL speed"}


def profile_controllers(
    profile: profiles.Profile | str, specs: Iterable[str | Path | StrideController], gait: Gait | None = None
) -> tuple[StrideController, ...]:
    """Controllers acting around ``gait`` (default: the profile's baseline), names unique. A spec is a
    registry spec (:func:`sebic.control.resolve`: ``open-loop``, ``lqr``, ``mpc``, ``PATH.pt``, ...),
    a controller, or ``rl`` / ``rl-push``: the profile's shipped policies (module docstring;
    ``FileNotFoundError`` if the profile ships none). A policy recording another profile is refused
    (``ValueError``)."""
    prof = profiles.load(profile)
    gait = prof.baseline_gait() if gait is None else gait
    specs = list(specs)
    if not specs:
        raise ValueError("no controllers given")
    out = []
    for spec in specs:
        key = spec.strip().lower() if isinstance(spec, str) else None
        if key in profiles.SHIPPED_POLICIES:
            controller = resolve(prof.policy_path(key), gait=gait)
            controller.name = POLICY_LABELS[key]
            what = f"the {prof.name} profile's {key} policy"
        else:
            controller = resolve(spec, gait=gait)
            what = f"controller {spec}"
        meta = getattr(controller, "meta", None)
        if isinstance(meta, dict):
            prof.check(meta.get("profile"), what)
        out.append(controller)
    names = [c.name for c in out]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(f"controller names must be unique, repeated: {dupes}")
    return tuple(out)
