"""Stride controllers by name or file: the registry behind ``--controller``/``--policy`` options.

A *spec* is a registered name (case-insensitive) or a path to a controller file:

=============  ==================================================================  ==============
spec           controller                                                          needs
=============  ==================================================================  ==============
``open-loop``  :class:`~sebic.control.controllers.OpenLoop`: the gait's ``theta*``  nothing
``lqr``        :class:`~sebic.control.controllers.Feedback`: the gait's LQR         nothing
``mpc``        :class:`~sebic.control.mpc.StrideMPC`: constrained stride MPC        nothing
``lookahead``  :class:`~sebic.control.lookahead.StrideLookahead`: sampled search    nothing
``oracle``     :class:`~sebic.control.lookahead.PushAwareLookahead`: told the push  nothing
``planner``    :class:`~sebic.control.recovery_planner.RecoveryPlanner`: plans it   nothing
``observer``   :class:`~sebic.control.push_observer.PushObserver`: estimates it     nothing
``guarded``    the observer with a speed guard in its search's cost                nothing
``rl``         the shipped policy of the learning layer                             torch
``PATH.pt``    a saved policy (``sebic train`` writes one)                          torch
=============  ==================================================================  ==============

Every factory takes the gait the controller acts around (:class:`sebic.optim.Gait`; default the
shipped baseline). Factories registered as ``"module:attribute"`` strings (as Gymnasium registers
environments) are imported only when asked for, so resolving ``open-loop`` never loads torch, and
this layer does not import the learning layer. :func:`register` and :func:`register_suffix` add
controllers; a factory must return an object with ``name`` and ``actions(states)``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from sebic.control.controllers import Feedback, OpenLoop, StrideController, validate_controller
from sebic.optim import Gait, load_baseline

#: ``factory(gait) -> controller`` for names; ``factory(path, gait) -> controller`` for file suffixes.
NamedFactory = Callable[[Gait], StrideController]
FileFactory = Callable[[Path, Gait], StrideController]


def _open_loop(gait: Gait) -> StrideController:
    return OpenLoop(gait.theta)


def _lqr(gait: Gait) -> StrideController:
    return Feedback(gait.controller())


_NAMED: dict[str, NamedFactory | str] = {
    "open-loop": _open_loop,
    "lqr": _lqr,
    "mpc": "sebic.control.mpc:mpc_controller",
    "lookahead": "sebic.control.lookahead:lookahead_controller",
    "oracle": "sebic.control.lookahead:oracle_controller",
    "planner": "sebic.control.recovery_planner:planner_controller",
    "observer": "sebic.control.push_observer:observer_controller",
    "guarded": "sebic.control.push_observer:guarded_controller",
    "rl": "sebic.rl.policy:shipped_controller",
}
_SUFFIXES: dict[str, FileFactory | str] = {".pt": "sebic.rl.policy:controller_from_file"}
#: The model-based controllers every study runs by default, in order.
BASELINE_NAMES: tuple[str, ...] = ("open-loop", "lqr")


def register(name: str, factory: NamedFactory | str, *, replace: bool = False) -> None:
    """Register ``factory`` (a callable or a ``"module:attribute"`` string) under ``name``."""
    key = _key(name)
    if key in _NAMED and not replace:
        raise ValueError(f"controller {name!r} is already registered (replace=True overrides it)")
    _NAMED[key] = factory


def register_suffix(suffix: str, factory: FileFactory | str, *, replace: bool = False) -> None:
    """Register ``factory(path, gait)`` for controller files ending in ``suffix`` (e.g. ``".pt"``)."""
    if not isinstance(suffix, str) or not suffix.startswith("."):
        raise ValueError(f"suffix must be a string starting with '.', got {suffix!r}")
    if suffix in _SUFFIXES and not replace:
        raise ValueError(f"controller files {suffix!r} already have a factory (replace=True overrides it)")
    _SUFFIXES[suffix] = factory


def available() -> tuple[str, ...]:
    """Registered names, then ``*SUFFIX`` for each registered file type."""
    return (*_NAMED, *(f"*{s}" for s in _SUFFIXES))


def _key(name: object) -> str:
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"a controller name must be a non-empty string, got {name!r}")
    return name.strip().lower()


def _load(factory: Callable | str) -> Callable:
    if callable(factory):
        return factory
    module, _, attr = factory.partition(":")
    target: object = importlib.import_module(module)
    for part in attr.split("."):
        target = getattr(target, part)
    return target


def resolve(spec: str | Path | StrideController, *, gait: Gait | None = None) -> StrideController:
    """The controller of ``spec`` (module docstring) acting around ``gait`` (default: the shipped baseline).

    A controller object is returned as it is (validated). An unknown name, or a path to a missing
    file or of an unregistered type, raises ``ValueError`` naming it and what is known.
    """
    if not isinstance(spec, str | Path):
        return validate_controller(spec)
    text = str(spec)
    key = _key(text)
    gait = load_baseline() if gait is None else gait
    if not isinstance(gait, Gait) or not gait.ok:
        raise ValueError("controllers act around an ok sebic.optim.Gait")
    if key in _NAMED:
        return validate_controller(_load(_NAMED[key])(gait))
    path = Path(text)
    factory = _SUFFIXES.get(path.suffix)
    if factory is None:
        raise ValueError(f"unknown controller {text!r}; known: {', '.join(available())}")
    if not path.is_file():
        raise ValueError(f"controller file {path} does not exist")
    return validate_controller(_load(factory)(path, gait))


def resolve_controllers(
    specs: Mapping[str, StrideController] | Iterable[StrideController | str | Path] | str | None,
    *,
    gait: Gait | None = None,
) -> tuple[StrideController, ...]:
    """Controllers in order, names unique: ``None`` is :data:`BASELINE_NAMES`; a mapping contributes
    its values; a sequence may mix controller objects and specs (:func:`resolve`). An empty
    selection or a repeated name raises ``ValueError``."""
    if specs is None:
        specs = BASELINE_NAMES
    if isinstance(specs, str | Path):
        specs = [specs]
    items = list(specs.values()) if isinstance(specs, Mapping) else list(specs)
    if not items:
        raise ValueError("no controllers given")
    gait = load_baseline() if gait is None and any(isinstance(i, str | Path) for i in items) else gait
    out = [resolve(item, gait=gait) for item in items]
    names = [c.name for c in out]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ValueError(f"controller names must be unique, repeated: {dupes}")
    return tuple(out)


def baseline_controllers(gait: Gait | None = None) -> dict[str, StrideController]:
    """``{"open-loop": OpenLoop(theta*), "LQR": Feedback(LQR)}`` of ``gait`` (default: the shipped baseline)."""
    gait = load_baseline() if gait is None else gait
    if not isinstance(gait, Gait):
        raise ValueError(f"gait must be a Gait, got {type(gait).__name__}")
    if not gait.ok:
        raise ValueError(f"gait is a failed gait: {gait.message}")
    controllers = resolve_controllers(BASELINE_NAMES, gait=gait)
    return {c.name: c for c in controllers}
