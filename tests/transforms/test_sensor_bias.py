"""Tests of dwqpp.transforms.sensor_bias (extrinsic calibration error p' = T_s E T_s^-1 p)."""

from __future__ import annotations

import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.transforms.se3 import quat_to_matrix, rpy_to_matrix
from dwqpp.transforms.sensor_bias import SensorBias, SensorBiasCfg, apply_extrinsic_error, sample_extrinsic_error
from tests.contract import TransformContract, make_env


def homogeneous(r: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
    m = torch.eye(4, dtype=r.dtype).repeat(r.shape[0], 1, 1)
    m[:, :3, :3], m[:, :3, 3] = r, t
    return m


@settings(max_examples=20, deadline=None)
@given(n=st.integers(1, 5), p=st.integers(1, 6), seed=st.integers(0, 2**16))
def test_equals_the_4x4_composition_and_is_rigid(n: int, p: int, seed: int) -> None:
    g = torch.Generator().manual_seed(seed)
    pts = torch.randn(n, p, 3, generator=g, dtype=torch.float64)
    mask = torch.rand(n, p, generator=g) < 0.7
    q = torch.randn(n, 4, generator=g, dtype=torch.float64)
    pose = torch.cat((torch.randn(n, 3, generator=g, dtype=torch.float64), q / q.norm(dim=-1, keepdim=True)), -1)
    r_e, t_e = sample_extrinsic_error(n, (0.2, 0.15, 0.1), (0.1, 0.1, 0.1), generator=g, like=pts)
    out = apply_extrinsic_error(pts, mask, pose, r_e, t_e)
    t_s = homogeneous(quat_to_matrix(pose[:, 3:]), pose[:, :3])
    m = t_s @ homogeneous(r_e, t_e) @ torch.linalg.inv(t_s)                 # T_s E T_s^-1
    want = (torch.cat((pts, torch.ones(n, p, 1, dtype=pts.dtype)), -1) @ m.mT)[..., :3] * mask[..., None]
    torch.testing.assert_close(out, want)
    assert not out[~mask].any()
    d_in, d_out = torch.cdist(pts, pts), torch.cdist(out, out)              # rigid: distances kept among valid
    both = mask[:, :, None] & mask[:, None, :]
    torch.testing.assert_close(d_out[both], d_in[both])


def test_identity_error_and_sensor_at_origin() -> None:
    pts, mask = torch.randn(2, 4, 3), torch.ones(2, 4, dtype=torch.bool)
    origin = torch.tensor([[0.0, 0, 0, 1, 0, 0, 0]]).expand(2, 7)
    eye = torch.eye(3).expand(2, 3, 3)
    torch.testing.assert_close(apply_extrinsic_error(pts, mask, origin, eye, torch.zeros(2, 3)), pts)
    r = rpy_to_matrix(torch.tensor([[0.0, 0.0, 0.1]] * 2))
    t = torch.tensor([[0.05, 0.0, 0.0]] * 2)
    torch.testing.assert_close(apply_extrinsic_error(pts, mask, origin, r, t), pts @ r.mT + t[:, None])


def test_sampled_errors_cover_the_paper_ranges() -> None:
    g = torch.Generator().manual_seed(0)
    like = torch.zeros(1, dtype=torch.float64)
    r, t = sample_extrinsic_error(20000, (0.2, 0.15, 0.1), (0.1, 0.1, 0.1), generator=g, like=like)
    roll, pitch, yaw = torch.atan2(r[:, 2, 1], r[:, 2, 2]), torch.asin(-r[:, 2, 0]), torch.atan2(r[:, 1, 0], r[:, 0, 0])
    for a, half in ((roll, 0.2), (pitch, 0.15), (yaw, 0.1)):
        assert a.abs().max() <= half + 1e-9 and a.abs().max() > 0.98 * half and abs(a.mean()) < 0.05 * half
    assert t.abs().max() <= 0.1 and (t.abs().amax(0) > 0.098).all()


def test_cfg_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="rpy_range"):
        SensorBiasCfg(rpy_range=(0.2, -0.1, 0.1))


def test_bias_is_constant_within_an_episode_and_resampled_at_reset() -> None:
    t = SensorBias(generator=torch.Generator().manual_seed(1))
    env = make_env(t, max_steps=10**6)
    td = env.reset()
    r0, t0 = t.r_err.clone(), t.t_err.clone()
    for _ in range(4):
        td = env.step(td.set("action", env.action_spec.rand())).get("next").exclude("reward", "done")
    assert torch.equal(t.r_err, r0) and torch.equal(t.t_err, t0)
    env.reset()
    assert not torch.equal(t.r_err, r0)


class TestSensorBiasContract(TransformContract):
    def make_transform(self, generator: torch.Generator) -> SensorBias:
        return SensorBias(generator=generator)
