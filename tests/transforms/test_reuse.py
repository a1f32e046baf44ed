"""Reuse outside the Go1 env: the transforms over a toy TorchRL env, and their cores on plain tensors."""

from __future__ import annotations

import torch
from torchrl.collectors import Collector
from torchrl.envs import Compose
from torchrl.envs.utils import check_env_specs

from dwqpp.transforms.delay import ProprioDelay, delay_select, sample_delay_steps
from dwqpp.transforms.history import push_history, refill_history
from dwqpp.transforms.memory import ExteroceptiveMemory, memory_init, memory_readout, memory_reset, memory_step
from dwqpp.transforms.point_noise import PointNoise, sample_noise_levels, sample_point_noise
from dwqpp.transforms.proprio_noise import ProprioNoise, add_uniform_noise
from dwqpp.transforms.sensor_bias import SensorBias, apply_extrinsic_error, sample_extrinsic_error
from tests.contract import full_chain, make_env


def test_memory_bias_delay_noise_over_the_toy_env() -> None:
    g = [torch.Generator().manual_seed(i) for i in range(4)]
    chain = Compose(SensorBias(generator=g[0]), PointNoise(generator=g[1]), ExteroceptiveMemory(),
                    ProprioDelay(generator=g[2]), ProprioNoise(generator=g[3]))
    env = make_env(chain, num_envs=5, max_steps=8)
    check_env_specs(env)
    data = env.rollout(20, break_when_any_done=False)                       # partial auto-resets on the way
    assert data.get(("next", "done")).any()
    nxt = data.get("next")
    assert nxt.get("memory_points").shape == (5, 20, 5 * 32, 3) and nxt.get("memory_mask").dtype == torch.bool
    assert all(torch.isfinite(v).all() for v in nxt.values(True, True) if v.is_floating_point())


def test_full_chain_in_a_collector() -> None:
    env = make_env(full_chain(), num_envs=4, max_steps=6)
    collector = Collector(env, policy=None, frames_per_batch=16, total_frames=32)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 2 and batches[0].get(("next", "proprio_history")).shape == (4, 4, 5, 45)


def test_cores_on_plain_tensors() -> None:
    """No TensorDict, no env: another robot with D = 20 proprio dims and 7-point scans at every 3rd step."""
    g = torch.Generator().manual_seed(0)
    n, s, d, h, k, p = 3, 4, 20, 4, 3, 7
    delay = sample_delay_steps(n, 0.0, 0.015, 0.005, generator=g, device=torch.device("cpu"))
    newest = torch.zeros(d, dtype=torch.bool)
    hist = torch.zeros(n, h, d)
    pose = torch.tensor([[0.3, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0]]).expand(n, 7)
    r_err, t_err = sample_extrinsic_error(n, (0.2, 0.15, 0.1), (0.1, 0.1, 0.1), generator=g, like=hist)
    _, amp = sample_noise_levels(n, ((0.0, 0.03), (0.03, 0.1)), (0.5, 0.5), generator=g, like=hist)
    q = torch.tensor([[1.0, 0.0, 0.0, 0.0]]).repeat(n, 1)
    world = torch.rand(n, p, 3, generator=g) + torch.tensor([1.0, -0.5, -0.3])  # static points [m]
    v = torch.tensor([[0.5, 0.0, 0.0]] * n)                                  # body velocity [m/s]
    mask = torch.ones(n, p, dtype=torch.bool)
    mem = memory_reset(memory_init(n, k, p, like=world), torch.ones(n, dtype=torch.bool), world, mask,
                       torch.zeros(n, dtype=torch.long), q)
    hist = refill_history(hist, torch.zeros(n, d), torch.ones(n, dtype=torch.bool))
    for t in range(1, 10):
        sub = torch.randn(n, s, d, generator=g)
        o = add_uniform_noise(delay_select(sub, delay, newest), torch.full((d,), 0.01), generator=g)
        hist = push_history(hist, o)
        scan = world - v[:, None] * 0.02 * t                                  # seen from the moved body
        noisy = apply_extrinsic_error(scan, mask, pose, r_err, t_err) + sample_point_noise(amp, p, generator=g)
        assert noisy.shape == scan.shape
        mem = memory_step(mem, scan, mask, torch.full((n,), t % 3 == 0), q, v, 0.02)
    pts, m, age = memory_readout(mem)
    assert hist.shape == (n, h, d) and torch.equal(hist[:, -1], o)
    assert pts.shape == (n, k * p, 3) and m.all() and age[:, :p].eq(0).all() and age[:, -p:].eq(6).all()
    for slot in range(k):  # scans of t = 9, 6, 3 all land on the static world seen from the body at t = 9
        torch.testing.assert_close(pts[:, slot * p:(slot + 1) * p], world - v[:, None] * 0.02 * 9)
