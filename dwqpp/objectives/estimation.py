"""Body-velocity estimation loss (DreamWaQ++ Eq. 6, Sec. Estimation Loss)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey
from torch import Tensor
from torchrl.objectives import LossModule

from dwqpp import keys


def estimation_loss(v_hat: Tensor, v: Tensor) -> Tensor:
    """L_est = MSE(ṽ_t, v_t) (DreamWaQ++ Eq. 6), mean over the 3 components. Returns [N].

    Args:
        v_hat: estimated body-frame linear velocity ṽ_t, [N, 3] [m/s].
        v: ground-truth body-frame linear velocity v_t, [N, 3] [m/s].

    Returns:
        Per-sample squared error averaged over the components, [N]; its batch mean is the paper's MSE.
    """
    return (v_hat - v).pow(2).mean(-1)  # [N]


@dataclass(frozen=True, kw_only=True)
class EstimationLossCfg:
    """Estimation loss L_est (DreamWaQ++ Eq. 6)."""

    weight: float = 1.0  # multiplier of L_est in the total loss

    def __post_init__(self) -> None:
        if not self.weight >= 0.0:
            raise ValueError(f"weight must be >= 0, got {self.weight}")


class EstimationLoss(LossModule):
    """TorchRL wrapper of :func:`estimation_loss`; writes ``loss_estimation`` and ``estimation_rmse`` [m/s].

    It owns no network: the input must already hold ṽ_t with its graph (e.g. the policy's TensorDictModule output).
    Keys (``set_keys``): ``v_hat`` ("v_hat", [N, 3]) and ``v`` ("base_lin_vel", [N, 3], ground truth).
    """

    @dataclass
    class _AcceptedKeys:
        v_hat: NestedKey = keys.V_HAT
        v: NestedKey = keys.BASE_LIN_VEL

    default_keys = _AcceptedKeys

    def __init__(self, cfg: EstimationLossCfg | None = None) -> None:
        super().__init__()
        self.cfg = cfg if cfg is not None else EstimationLossCfg()

    def terms(self, get: Callable[[NestedKey], Tensor]) -> dict[str, Tensor]:
        """The weighted batch mean of :func:`estimation_loss` and its RMSE, reading the inputs with ``get(key)``
        (a tensordict's ``get`` or a dict's ``__getitem__``: the fused update calls it on plain tensors)."""
        v = get(self.tensor_keys.v).detach()  # target: never differentiated  # pyright: ignore[reportAttributeAccessIssue]
        mse = estimation_loss(get(self.tensor_keys.v_hat), v).mean()  # pyright: ignore[reportAttributeAccessIssue]
        return {"loss_estimation": self.cfg.weight * mse, "estimation_rmse": mse.detach().sqrt()}

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        """Returns the weighted batch mean of :func:`estimation_loss` and its RMSE."""
        return TensorDict(self.terms(tensordict.get))
