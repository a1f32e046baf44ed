from __future__ import annotations

import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from tensordict import TensorDict

from dwqpp.objectives.estimation import EstimationLoss, EstimationLossCfg, estimation_loss


def test_estimation_loss_hand_computed() -> None:
    v_hat = torch.tensor([[1.0, 2.0, 3.0], [0.5, 0.5, 0.5]])
    v = torch.tensor([[1.0, 0.0, 0.0], [0.5, 0.5, 0.5]])
    # row 0: errors (0, 2, 3) -> squares (0, 4, 9) -> mean 13/3; row 1: exact -> 0
    torch.testing.assert_close(estimation_loss(v_hat, v), torch.tensor([13.0 / 3.0, 0.0]))


@settings(max_examples=25, deadline=None)
@given(n=st.integers(1, 6), seed=st.integers(0, 2**16))
def test_estimation_loss_matches_mse_and_is_nonnegative(n: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    v_hat, v = torch.randn(n, 3, generator=g), torch.randn(n, 3, generator=g)
    out = estimation_loss(v_hat, v)
    assert out.shape == (n,) and bool((out >= 0).all())
    torch.testing.assert_close(out.mean(), torch.nn.functional.mse_loss(v_hat, v))


def test_estimation_loss_module_weight_keys_and_grad() -> None:
    v_hat = torch.tensor([[1.0, 2.0, 3.0]], requires_grad=True)
    td = TensorDict({"est": v_hat, "base_lin_vel": torch.tensor([[1.0, 0.0, 0.0]])}, [1])
    loss = EstimationLoss(EstimationLossCfg(weight=3.0))
    loss.set_keys(v_hat="est")
    out = loss(td)
    torch.testing.assert_close(out["loss_estimation"], torch.tensor(13.0))  # 3 * 13/3
    torch.testing.assert_close(out["estimation_rmse"], torch.tensor(13.0 / 3.0).sqrt())
    out["loss_estimation"].backward()
    assert v_hat.grad is not None and v_hat.grad.abs().sum() > 0
