"""The trust-region guard's tools: the policy KL of a minibatch, and taking the last optimizer step back."""

from __future__ import annotations

from collections.abc import Mapping

import torch


def policy_kl(parts: list[tuple[float, Mapping[str, torch.Tensor]]]) -> float:
    """Weighted mean over the chunks of a minibatch of the policy KL (exact Gaussian, else ClipPPOLoss' estimate)."""
    return sum(w * float(o.get("kl_gauss", o.get("kl_approx", torch.tensor(0.0)))) for w, o in parts)


class StepUndo:
    """The parameters and the optimizer's state as they were before the last step, to take that step back.

    ``save`` copies into buffers kept between calls (CPU preset: 273k parameters, 3.3 MB with Adam's moments,
    0.6 ms), ``restore`` copies them back. The trust-region guard of the trainer's update (``ppo.max_kl``) uses it:
    a fixed-lr PPO run diverged in two iterations (approximate KL 0.6 -> 817 -> 5.6e7, action-rate cost -8.7e5 per
    step), and an undone step never reaches a rollout.
    """

    def __init__(self, params: list[torch.nn.Parameter], optim: torch.optim.Optimizer) -> None:
        self.params, self.optim = params, optim
        self._buf: list[torch.Tensor] | None = None
        self._had_state = False

    def _tensors(self) -> list[torch.Tensor]:
        out = [p.detach() for p in self.params]
        for p in self.params:
            out += [v for _, v in sorted(self.optim.state.get(p, {}).items()) if torch.is_tensor(v)]
        return out

    def save(self) -> None:
        tensors = self._tensors()
        self._had_state = len(tensors) > len(self.params)
        if self._buf is None or len(self._buf) != len(tensors):
            self._buf = [t.clone() for t in tensors]
        else:
            torch._foreach_copy_(self._buf, tensors)  # pyright: ignore[reportPrivateImportUsage]

    def restore(self) -> None:
        if self._buf is None:
            raise RuntimeError("StepUndo.restore() before save()")
        if not self._had_state:                     # the undone step was the optimizer's first: it had no state
            torch._foreach_copy_([p.detach() for p in self.params], self._buf[:len(self.params)])  # pyright: ignore[reportPrivateImportUsage]
            self.optim.state.clear()
            return
        torch._foreach_copy_(self._tensors(), self._buf)  # pyright: ignore[reportPrivateImportUsage]
