"""Plumbing shared by the stateful observation transforms: reset rows, injected sampling, the on/off switch."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torch import Tensor, nn
from torchrl.envs.transforms import Transform


def reset_rows(td: TensorDictBase, n: int, device: torch.device) -> Tensor:
    """Rows being reset, [N] bool: the ``"_reset"`` entry ([N, 1] at the boundary), all rows when it is absent."""
    reset = td.get("_reset", None)
    if reset is None:
        return torch.ones(n, dtype=torch.bool, device=device)
    return reset.reshape(n, -1).any(-1).to(device)


def rand(shape: Sequence[int], *, generator: torch.Generator, like: Tensor) -> Tensor:
    """u ~ U[0, 1) of ``shape``, drawn on the generator's device then moved to ``like``'s device and dtype."""
    u = torch.rand(tuple(shape), generator=generator, device=generator.device)
    return u.to(device=like.device, dtype=like.dtype)


def uniform(low: Tensor | float, high: Tensor | float, shape: Sequence[int], *, generator: torch.Generator,
            like: Tensor) -> Tensor:
    """x ~ U[low, high) of ``shape`` (low and high broadcast against it)."""
    return low + (high - low) * rand(shape, generator=generator, like=like)


def set_evaluation(module: nn.Module, flag: bool = True) -> int:
    """Switch every dwqpp observation transform under ``module`` (a TransformedEnv, a Compose, ...) to evaluation.

    The switch is ours, not ``nn.Module.eval()``: TorchRL calls ``eval()`` on every transform it attaches to a
    TransformedEnv, so the module flag cannot tell training rollouts from evaluation ones. Returns how many
    transforms were switched.
    """
    found = [m for m in module.modules() if isinstance(m, ObsTransform)]
    for m in found:
        m.evaluating = flag
    return len(found)


class ObsTransform(Transform):
    """Base of the dwqpp observation transforms: state in buffers, ``enabled`` switch, no replay-buffer path.

    A transform is *active* when ``enabled`` is set and either it is not evaluating or its ``in_eval`` is set
    (see :func:`set_evaluation`). Inactive randomisers pass their inputs through unchanged. ``enabled`` and
    ``evaluating`` may be flipped at run time; the Cfg stays frozen.
    """

    def __init__(self, in_keys: Sequence[str], out_keys: Sequence[str], *, enabled: bool = True,
                 in_eval: bool = True, generator: torch.Generator | None = None) -> None:
        super().__init__(in_keys=list(in_keys), out_keys=list(out_keys))
        self.enabled = enabled
        self.in_eval = in_eval
        self.evaluating = False
        self.generator = generator

    def rng(self) -> torch.Generator:
        """The transform's generator; a randomiser built without one is an error here, before any draw."""
        if self.generator is None:
            raise ValueError(f"{type(self).__name__} draws random numbers: pass generator=torch.Generator(...)")
        return self.generator

    @property
    def active(self) -> bool:
        """Whether the mechanism is applied now (see the class docstring)."""
        return self.enabled and (self.in_eval or not self.evaluating)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Not supported: the transform is stateful per robot and per step, a replay-buffer sample has no such state."""
        raise NotImplementedError(
            f"{type(self).__name__} keeps per-robot state across env steps; use it inside a TransformedEnv, "
            "not on replay-buffer samples (store its outputs in the buffer instead)"
        )

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        raise NotImplementedError(f"{type(self).__name__} is driven by _step and _reset only")

    def need(self, td: TensorDictBase, key: str) -> Tensor:
        """``td[key]``, or a KeyError that names the key, the config field holding it and the keys the env wrote."""
        value = td.get(key, None)
        if value is None:
            cfg = getattr(self, "cfg", None)
            fields = [f.name for f in dataclasses.fields(cfg) if getattr(cfg, f.name) == key] if cfg else []
            where = f" ({type(cfg).__name__}.{fields[0]})" if fields else ""
            raise KeyError(f"{type(self).__name__}: no {key!r}{where} in the tensordict, which holds "
                           f"{sorted(str(k) for k in td.keys())}; set the field to the env's key")
        return value

    def env_dt(self) -> float | None:
        """The control period of the env this transform is attached to (its base env's ``dt``), if it says."""
        parent = self.parent
        dt = getattr(getattr(parent, "base_env", None), "dt", None) if parent is not None else None
        return float(dt) if isinstance(dt, (int, float)) else None

    def register_state(self, *names: str, dtype: torch.dtype = torch.float32) -> None:
        """Per-robot state buffers, empty until the first reset allocates them (their row count is the batch's)."""
        for name in names:
            self.register_buffer(name, torch.zeros(0, dtype=dtype))

    def rows_to_reset(self, tensordict: TensorDictBase, ref: Tensor, state: Tensor) -> tuple[Tensor, bool]:
        """(rows being reset [N] bool, whether the state must be allocated now) at a reset.

        ``ref`` [N, ...] is an input of the reset (it gives N and the device); ``state`` one of the transform's
        buffers. Allocation is due when ``state`` does not hold N rows, which needs a reset of all N rows (the
        first one): a partial first reset raises.
        """
        n = ref.shape[0]
        rows = reset_rows(tensordict, n, ref.device)
        if state.shape[0] == n:
            return rows, False
        if not bool(rows.all()):
            raise RuntimeError(f"{type(self).__name__}: the first reset must cover all {n} rows (state not allocated)")
        return rows, True
