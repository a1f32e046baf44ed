"""Tests of dwqpp.transforms.se3 (rotations and SE(3) maps of point clouds)."""

from __future__ import annotations

import math

import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.transforms.se3 import inverse_transform_points, quat_to_matrix, rpy_to_matrix, transform_points
from tests.toy_env import rpy_to_quat


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**16), n=st.integers(1, 5), p=st.integers(1, 6))
def test_rotations_are_orthonormal_and_agree(seed: int, n: int, p: int) -> None:
    g = torch.Generator().manual_seed(seed)
    rpy = (2 * torch.rand(n, 3, generator=g, dtype=torch.float64) - 1) * torch.tensor([math.pi, 1.5, math.pi])
    r = rpy_to_matrix(rpy)
    torch.testing.assert_close(r @ r.mT, torch.eye(3, dtype=r.dtype).expand(n, 3, 3))
    torch.testing.assert_close(torch.linalg.det(r), torch.ones(n, dtype=r.dtype))
    torch.testing.assert_close(quat_to_matrix(rpy_to_quat(*rpy.unbind(-1))), r)
    x, t = torch.randn(n, p, 3, generator=g, dtype=torch.float64), torch.randn(n, 3, generator=g, dtype=torch.float64)
    torch.testing.assert_close(inverse_transform_points(transform_points(x, r, t), r, t), x)
    torch.testing.assert_close(transform_points(x, r, t), torch.einsum("nij,npj->npi", r, x) + t[:, None])


def test_known_rotations() -> None:
    half = math.sqrt(0.5)
    z90 = quat_to_matrix(torch.tensor([half, 0.0, 0.0, half]))             # 90 deg about z: x -> y
    torch.testing.assert_close(z90 @ torch.tensor([1.0, 0, 0]), torch.tensor([0.0, 1, 0]))
    pitch = rpy_to_matrix(torch.tensor([0.0, 0.5, 0.0]))                   # positive pitch tilts x down
    assert (pitch @ torch.tensor([1.0, 0, 0]))[2] < 0
