"""Memory ablations of the exteroceptive branch (DreamWaQ++ Sec. Ablation Study: "no memory", "implicit memory").

Memory layout (the contract with ``dwqpp.transforms.memory``, Eq. 2-3): ``memory_points`` [N, K*P, 3] holds K
scans of P points each as consecutive blocks, newest first as Eq. 2 writes it (block 0 is o^e_t);
``newest_first=False`` reads block K-1 as the newest instead.

- "no memory": the same encoder fed with the newest scan only, :func:`newest_scan`.
- "implicit memory": each of the K scans is encoded separately by the shared PointNet (+ confidence filter), and an
  LSTM runs over the K per-scan features, oldest to newest, from a zero state; its last hidden state replaces the
  pooled memory feature. The window is fixed (the same K scans the explicit memory uses), so the module is
  stateless per sample: rollouts and PPO minibatches need no recurrent state and no BPTT across control steps.
  The proprioception enters through z^p and the mixer as in the full model. For the LSTM to do the motion
  compensation implicitly, feed scans that are *not* re-projected (each in the body frame at its own scan time);
  fed re-projected scans it still learns the temporal aggregation.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from dwqpp.modules.point_encoder import PointEncoder


def split_scans(x: Tensor, num_scans: int) -> Tensor:
    """[N, K*P, ...] -> [N, K, P, ...] (K = ``num_scans`` consecutive blocks)."""
    n, m = x.shape[0], x.shape[1]
    if not torch.jit.is_tracing() and m % num_scans != 0:  # pyright: ignore[reportPrivateImportUsage]
        raise ValueError(f"memory of {m} points is not {num_scans} scans of equal size")
    return x.reshape(n, num_scans, m // num_scans, *x.shape[2:])


def newest_scan(
    points: Tensor, mask: Tensor, age: Tensor | None, num_scans: int, newest_first: bool = True
) -> tuple[Tensor, Tensor, Tensor | None]:
    """o^e_t out of o^{e,K}_t (Eq. 2): the newest of K blocks. [N, K*P, 3], [N, K*P] -> [N, P, 3], [N, P]."""
    k = 0 if newest_first else num_scans - 1
    pts = split_scans(points, num_scans)[:, k]  # [N, P, 3]
    msk = split_scans(mask, num_scans)[:, k]  # [N, P]
    return pts, msk, (None if age is None else split_scans(age, num_scans)[:, k])


class ImplicitMemoryEncoder(nn.Module):
    """LSTM over per-scan PointNet features: [N, K*P, 3] -> [N, hidden] ("implicit memory" ablation).

    Args:
        point_encoder: the shared PointNet + confidence filter (output C).
        num_scans: K, scans in the window.
        hidden: LSTM hidden size (the output size).
        newest_first: memory layout, see the module docstring.
    """

    def __init__(self, point_encoder: PointEncoder, num_scans: int = 5, hidden: int = 64, newest_first: bool = True):
        super().__init__()
        self.point_encoder = point_encoder
        self.lstm = nn.LSTM(point_encoder.out_dim, hidden, batch_first=True)
        self.num_scans, self.newest_first, self.out_dim = num_scans, newest_first, hidden

    def forward(self, points: Tensor, mask: Tensor, age: Tensor | None = None) -> Tensor:
        """points [N, K*P, 3], mask [N, K*P], age [N, K*P] | None -> last LSTM hidden state [N, hidden]."""
        n, k = points.shape[0], self.num_scans
        pts = split_scans(points, k).flatten(0, 1)  # [N*K, P, 3]
        msk = split_scans(mask, k).flatten(0, 1)  # [N*K, P]
        ag = None if age is None else split_scans(age, k).flatten(0, 1)  # [N*K, P]
        f = self.point_encoder(pts, msk, ag).reshape(n, k, -1)  # [N, K, C]
        if self.newest_first:
            f = f.flip(1)  # the LSTM runs oldest -> newest
        _, (h_n, _) = self.lstm(f)  # h_n: [1, N, hidden], zero initial state
        return h_n[-1]
