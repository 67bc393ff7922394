"""The state encoder: an autoencoder 6 -> 3 -> 6 on impact states (paper, section 2-1).

The policy sees the impact state ``s = [theta_hip, theta_knee, omega_hip, omega_knee, v_x, v_y]``
through a 3-D code. :class:`StateEncoder` is the paper's four-layer network with activations ReLU,
Linear, ReLU, Sigmoid, preceded by a fixed input normalisation::

    x_n = (s - low) / (high - low)                    # min-max from the training set, to [0, 1]
    h1  = ReLU(Linear(6, hidden)(x_n))                # layer 1, ReLU
    z   = Linear(hidden, 3)(h1)                       # layer 2, Linear: the 3-D code
    h2  = ReLU(Linear(3, hidden)(z))                  # layer 3, ReLU
    x_r = Sigmoid(Linear(hidden, 6)(h2))              # layer 4, Sigmoid: back in the normalised space
    s_r = low + x_r (high - low)

``low`` and ``high`` are the training set's per-component minimum and maximum, widened by
``margin`` (default 5 %) of the range on each side so that the Sigmoid need not saturate at the
training extremes and evaluation states slightly outside the training range stay representable.
They are buffers of the module (saved with it), as are the code's bounds ``code_low`` /
``code_high`` (its range on the training set, widened; used by :class:`EncodedObservation`).

:func:`train_encoder` splits the states 70 / 30 (seeded permutation), fits the network with Adam on
the mean squared error of the normalised reconstruction (minibatches, deterministic for a seed:
``torch.manual_seed`` and a single intra-op thread while training), and evaluates it on the 30 %.

Evaluation metrics (:class:`EncoderReport`), all on the held-out 30 %:

- ``eval_mse``: mean squared reconstruction error in the normalised space (the training loss);
- ``eval_r2``: per component, ``1 - sum (s_r - s)^2 / sum (s - mean s)^2``, and their mean;
- ``accuracy``: the share of evaluation states whose reconstruction is within ``tolerance``
  (5 %) of the component's range on *every* one of the six components, the range being the
  training set's ``max - min`` (without the margin). The paper's "97 % evaluation accuracy" does
  not say what it measures; this is our definition of it.

:meth:`StateEncoder.save` / :meth:`StateEncoder.load` write and read one ``.pt`` file (config,
state dict with the normalisation, the training report and the profile), so it can be bundled with a
policy. ``sebic encoder --profile NAME`` grows the training set around that profile's gait and writes
the file; the shipped ones are ``sebic/data/encoder_<profile>.pt`` (``make encoders``).
"""

from __future__ import annotations

import dataclasses
import io
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import gymnasium as gym
import numpy as np
import torch
from torch import nn

STATE_DIM = 6
CODE_DIM = 3
FORMAT = "sebic.state_encoder/1"
#: Reconstruction tolerance of the accuracy metric, a share of each component's training range.
TOLERANCE = 0.05


@dataclass(frozen=True)
class EncoderReport:
    """How a :class:`StateEncoder` was trained and how well it reconstructs held-out states.

    ``n_train`` / ``n_eval`` the split sizes; ``train_mse`` / ``eval_mse`` the mean squared error of
    the normalised reconstruction; ``eval_r2`` (6,) the per-component coefficient of determination
    on the evaluation set and ``eval_r2_mean`` their mean; ``accuracy`` the share of evaluation
    states whose every component is reconstructed within ``tolerance`` of that component's
    training range (``max - min``); ``eval_max_error`` (6,) the largest absolute error per component
    in state units; ``train_time`` (s) of the optimisation; ``n_parameters`` of the network.
    """

    n_train: int
    n_eval: int
    train_mse: float
    eval_mse: float
    eval_r2: tuple[float, ...]
    eval_r2_mean: float
    accuracy: float
    tolerance: float
    eval_max_error: tuple[float, ...]
    epochs: int
    seed: int
    train_time: float
    n_parameters: int

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EncoderReport:
        data = dict(data)
        for name in ("eval_r2", "eval_max_error"):
            data[name] = tuple(float(v) for v in data[name])
        return cls(**data)

    def summary(self) -> str:
        r2 = ", ".join(f"{v:.3f}" for v in self.eval_r2)
        return (
            f"train {self.n_train} / eval {self.n_eval}: eval MSE {self.eval_mse:.2e} (normalised), "
            f"R^2 mean {self.eval_r2_mean:.4f} [{r2}], accuracy {100 * self.accuracy:.1f} % "
            f"(every component within {100 * self.tolerance:.0f} % of its range), "
            f"{self.n_parameters} parameters, {self.train_time:.1f} s"
        )


class StateEncoder(nn.Module):
    """Autoencoder 6 -> ``hidden`` -> 3 -> ``hidden`` -> 6 with min-max input normalisation.

    ``encoder`` is ``Sequential(Linear(6, hidden), ReLU(), Linear(hidden, 3))`` and ``decoder``
    ``Sequential(Linear(3, hidden), ReLU(), Linear(hidden, 6), Sigmoid())`` (see the module
    docstring). ``low`` / ``high`` (6,) define the normalisation; ``code_low`` / ``code_high`` (3,)
    the observation box of the code. A fresh module has the identity-like normalisation
    ``[0, 1]^6`` and code bounds ``[-1, 1]^3``; :func:`train_encoder` sets them.

    :meth:`encode` and :meth:`decode` take a tensor (returned as a tensor, differentiable) or
    array-like (returned as a float64 NumPy array, no gradient); ``(6,)`` / ``(3,)`` or batches.
    """

    def __init__(self, hidden: int = 32) -> None:
        super().__init__()
        if isinstance(hidden, bool) or not isinstance(hidden, int) or hidden < 1:
            raise ValueError(f"hidden must be a positive integer, got {hidden!r}")
        self.hidden = hidden
        self.encoder = nn.Sequential(nn.Linear(STATE_DIM, hidden), nn.ReLU(), nn.Linear(hidden, CODE_DIM))
        self.decoder = nn.Sequential(nn.Linear(CODE_DIM, hidden), nn.ReLU(), nn.Linear(hidden, STATE_DIM), nn.Sigmoid())
        self.register_buffer("low", torch.zeros(STATE_DIM))
        self.register_buffer("high", torch.ones(STATE_DIM))
        self.register_buffer("code_low", -torch.ones(CODE_DIM))
        self.register_buffer("code_high", torch.ones(CODE_DIM))
        self.report: EncoderReport | None = None
        #: The profile whose gait the training states were grown around (None: not recorded, the paper's).
        self.profile: str | None = None

    # -- normalisation -------------------------------------------------------------------------
    def set_normalisation(self, states: np.ndarray, margin: float = 0.05) -> None:
        """Min-max normalisation from ``states`` (n, 6), widened by ``margin`` of the range per side."""
        x = _as_states(states)
        lo, hi = x.min(axis=0), x.max(axis=0)
        span = np.where(hi > lo, hi - lo, 1.0)
        self.low.copy_(torch.as_tensor(lo - margin * span, dtype=self.low.dtype))
        self.high.copy_(torch.as_tensor(hi + margin * span, dtype=self.high.dtype))

    def normalise(self, s: torch.Tensor) -> torch.Tensor:
        return (s - self.low) / (self.high - self.low)

    def denormalise(self, x: torch.Tensor) -> torch.Tensor:
        return self.low + x * (self.high - self.low)

    # -- the network ---------------------------------------------------------------------------
    def encode(self, s: torch.Tensor | np.ndarray) -> torch.Tensor | np.ndarray:
        """The 3-D code of impact state(s) ``s`` (..., 6)."""
        return self._call(s, STATE_DIM, lambda t: self.encoder(self.normalise(t)))

    def decode(self, z: torch.Tensor | np.ndarray) -> torch.Tensor | np.ndarray:
        """The reconstructed impact state(s) (..., 6), in state units, of code(s) ``z`` (..., 3)."""
        return self._call(z, CODE_DIM, lambda t: self.denormalise(self.decoder(t)))

    def forward(self, s: torch.Tensor) -> torch.Tensor:
        """The normalised reconstruction (..., 6) in ``(0, 1)`` of states ``s`` (the training target
        is ``normalise(s)``); ``decode(encode(s))`` is the same in state units."""
        return self.decoder(self.encoder(self.normalise(s)))

    def reconstruct(self, s: torch.Tensor | np.ndarray) -> torch.Tensor | np.ndarray:
        """``decode(encode(s))``, in state units."""
        return self._call(s, STATE_DIM, lambda t: self.denormalise(self.forward(t)))

    def _call(self, value: torch.Tensor | np.ndarray, size: int, fn) -> torch.Tensor | np.ndarray:
        if isinstance(value, torch.Tensor):
            if value.shape[-1:] != (size,):
                raise ValueError(f"expected a tensor of shape (..., {size}), got {tuple(value.shape)}")
            return fn(value.to(self.low.dtype))
        arr = np.asarray(value, dtype=float)
        if arr.ndim not in (1, 2) or arr.shape[-1] != size:
            raise ValueError(f"expected an array of shape ({size},) or (n, {size}), got {arr.shape}")
        with torch.no_grad():
            return fn(torch.as_tensor(arr, dtype=self.low.dtype)).double().numpy()

    @property
    def n_parameters(self) -> int:
        return sum(p.numel() for p in self.parameters())

    # -- persistence ---------------------------------------------------------------------------
    def save(self, path: str | Path | BinaryIO) -> str | Path | BinaryIO:
        """Write config, state dict (weights and normalisation) and report as one ``.pt`` file."""
        payload = {
            "format": FORMAT,
            "config": {"hidden": self.hidden, "state_dim": STATE_DIM, "code_dim": CODE_DIM},
            "state_dict": {k: v.detach().clone() for k, v in self.state_dict().items()},
            "report": self.report.to_dict() if self.report is not None else None,
            "profile": self.profile,
        }
        torch.save(payload, path)
        return path

    @classmethod
    def load(cls, path: str | Path | BinaryIO) -> StateEncoder:
        """Read a file written by :meth:`save` (``weights_only``: plain tensors and containers)."""
        payload = torch.load(path, map_location="cpu", weights_only=True)
        if not isinstance(payload, dict) or payload.get("format") != FORMAT:
            raise ValueError(f"not a state encoder file (format {FORMAT!r} expected)")
        cfg = payload["config"]
        if cfg.get("state_dim") != STATE_DIM or cfg.get("code_dim") != CODE_DIM:
            raise ValueError(f"state encoder file has dims {cfg}, expected {STATE_DIM} -> {CODE_DIM}")
        enc = cls(hidden=int(cfg["hidden"]))
        enc.load_state_dict(payload["state_dict"])
        if payload.get("report") is not None:
            enc.report = EncoderReport.from_dict(payload["report"])
        profile = payload.get("profile")
        enc.profile = profile if isinstance(profile, str) else None
        enc.eval()
        return enc

    def to_bytes(self) -> bytes:
        buf = io.BytesIO()
        self.save(buf)
        return buf.getvalue()

    @classmethod
    def from_bytes(cls, data: bytes) -> StateEncoder:
        return cls.load(io.BytesIO(data))


def _as_states(states: object) -> np.ndarray:
    x = np.asarray(states, dtype=float)
    if x.ndim != 2 or x.shape[1] != STATE_DIM or x.shape[0] < 1:
        raise ValueError(f"states must have shape (n, {STATE_DIM}) with n >= 1, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("states must be finite")
    return x


def reconstruction_metrics(
    encoder: StateEncoder, states: np.ndarray, value_range: np.ndarray, tolerance: float = TOLERANCE
) -> dict[str, Any]:
    """``mse`` (normalised), ``r2`` (6,), ``r2_mean``, ``accuracy`` and ``max_error`` (6,) of
    ``encoder`` on ``states`` (n, 6); ``value_range`` (6,) is the range the tolerance is a share of."""
    x = _as_states(states)
    rec = encoder.reconstruct(x)
    with torch.no_grad():
        xn = encoder.normalise(torch.as_tensor(x, dtype=encoder.low.dtype))
        mse = float(torch.mean((encoder.forward(torch.as_tensor(x, dtype=encoder.low.dtype)) - xn) ** 2))
    err = rec - x
    sst = np.sum((x - x.mean(axis=0)) ** 2, axis=0)
    r2 = 1.0 - np.sum(err**2, axis=0) / np.where(sst > 0, sst, np.inf)
    within = np.all(np.abs(err) <= tolerance * np.asarray(value_range, dtype=float), axis=1)
    return {
        "mse": mse,
        "r2": r2,
        "r2_mean": float(np.mean(r2)),
        "accuracy": float(np.mean(within)),
        "max_error": np.max(np.abs(err), axis=0),
    }


def train_encoder(
    states: np.ndarray,
    *,
    seed: int = 0,
    hidden: int = 128,
    epochs: int = 1000,
    lr: float = 5e-3,
    split: float = 0.7,
    batch_size: int = 512,
    margin: float = 0.05,
    code_margin: float = 0.5,
    tolerance: float = TOLERANCE,
) -> tuple[StateEncoder, EncoderReport]:
    """Train a :class:`StateEncoder` on impact states (n, 6); returns it (in eval mode) and its report.

    The states are shuffled by ``numpy.random.default_rng(seed)`` and split ``split`` / ``1 - split``
    into training and evaluation sets. The normalisation is the training set's min-max (widened by
    ``margin``), the loss the MSE of the normalised reconstruction, the optimiser Adam at ``lr``
    with a cosine decay to ``lr / 20`` over ``epochs`` epochs of minibatches of ``batch_size``.
    Deterministic for ``seed`` (``torch.manual_seed(seed)``, one intra-op thread while training).
    The code bounds are the code's range on the training set widened by ``code_margin`` of it per
    side. The report's metrics are on the evaluation set (see the module docstring).
    """
    x = _as_states(states)
    if not 0.0 < float(split) < 1.0:
        raise ValueError(f"split must be in (0, 1), got {split!r}")
    for name, value in (("epochs", epochs), ("batch_size", batch_size)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    n_train = int(round(split * x.shape[0]))
    if n_train < 1 or n_train >= x.shape[0]:
        raise ValueError(f"a split of {split} leaves an empty set with {x.shape[0]} states")
    order = np.random.default_rng(seed).permutation(x.shape[0])
    train, evaluation = x[order[:n_train]], x[order[n_train:]]

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        t_start = time.perf_counter()
        torch.manual_seed(seed)
        model = StateEncoder(hidden=hidden)
        model.set_normalisation(train, margin=margin)
        xt = torch.as_tensor(train, dtype=torch.float32)
        target = model.normalise(xt)
        gen = torch.Generator().manual_seed(seed)
        opt = torch.optim.Adam(model.parameters(), lr=lr)
        sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=epochs, eta_min=lr / 20)
        model.train()
        for _ in range(epochs):
            perm = torch.randperm(n_train, generator=gen)
            for start in range(0, n_train, batch_size):
                idx = perm[start : start + batch_size]
                opt.zero_grad()
                loss = torch.mean((model.decoder(model.encoder(target[idx])) - target[idx]) ** 2)
                loss.backward()
                opt.step()
            sched.step()
        model.eval()
        train_time = time.perf_counter() - t_start
        with torch.no_grad():
            code = model.encoder(target)
            c_lo, c_hi = code.min(dim=0).values, code.max(dim=0).values
            c_span = torch.clamp(c_hi - c_lo, min=1e-6)
            model.code_low.copy_(c_lo - code_margin * c_span)
            model.code_high.copy_(c_hi + code_margin * c_span)
        value_range = np.where(train.max(0) > train.min(0), train.max(0) - train.min(0), 1.0)
        tr = reconstruction_metrics(model, train, value_range, tolerance)
        ev = reconstruction_metrics(model, evaluation, value_range, tolerance)
    finally:
        torch.set_num_threads(threads)
    report = EncoderReport(
        n_train=n_train,
        n_eval=int(evaluation.shape[0]),
        train_mse=tr["mse"],
        eval_mse=ev["mse"],
        eval_r2=tuple(float(v) for v in ev["r2"]),
        eval_r2_mean=ev["r2_mean"],
        accuracy=ev["accuracy"],
        tolerance=float(tolerance),
        eval_max_error=tuple(float(v) for v in ev["max_error"]),
        epochs=epochs,
        seed=int(seed),
        train_time=train_time,
        n_parameters=model.n_parameters,
    )
    model.report = report
    return model, report


class EncodedObservation(gym.ObservationWrapper):
    """Observe the 3-D code of the impact state instead of the state itself.

    Works with any env whose observation space is a ``Box`` of shape ``(6,)`` holding the impact
    state ``[theta_hip, theta_knee, omega_hip, omega_knee, v_x, v_y]``. The new observation space is
    a float32 ``Box`` of shape ``(3,)`` with the encoder's ``code_low`` / ``code_high`` (the code's
    range on the training set, widened); codes outside it are clipped to it when ``clip`` (default),
    so every observation is in the space. The encoder is frozen (eval mode, no gradient).
    """

    def __init__(self, env: gym.Env, encoder: StateEncoder, *, clip: bool = True) -> None:
        super().__init__(env)
        space = env.observation_space
        if not isinstance(space, gym.spaces.Box) or space.shape != (STATE_DIM,):
            raise ValueError(f"EncodedObservation needs a Box observation of shape ({STATE_DIM},), got {space}")
        if not isinstance(encoder, StateEncoder):
            raise ValueError(f"encoder must be a StateEncoder, got {type(encoder).__name__}")
        self.encoder = encoder.eval()
        for p in self.encoder.parameters():
            p.requires_grad_(False)
        self.clip = clip
        self._low = encoder.code_low.detach().double().numpy().astype(np.float32)
        self._high = encoder.code_high.detach().double().numpy().astype(np.float32)
        self.observation_space = gym.spaces.Box(low=self._low, high=self._high, dtype=np.float32)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        code = np.asarray(self.encoder.encode(np.asarray(observation, dtype=float)), dtype=np.float32)
        return np.clip(code, self._low, self._high) if self.clip else code
