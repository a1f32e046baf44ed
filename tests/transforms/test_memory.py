"""Tests of dwqpp.transforms.memory (exteroceptive memory, DreamWaQ++ Eq. 2-3)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp.envs import layout
from dwqpp.transforms.memory import (
    ExteroceptiveMemory,
    MemoryCfg,
    memory_init,
    memory_readout,
    memory_reset,
    memory_step,
)
from dwqpp.transforms.se3 import quat_to_matrix
from tests.contract import TransformContract, make_env
from tests.toy_env import rpy_to_quat

DT = 0.02


def random_quat(n: int, g: torch.Generator) -> torch.Tensor:
    q = torch.randn(n, 4, generator=g, dtype=torch.float64)
    return q / q.norm(dim=-1, keepdim=True)


@settings(max_examples=15, deadline=None)
@given(n=st.integers(1, 4), k=st.integers(1, 4), p=st.integers(1, 5), steps=st.integers(1, 14),
       seed=st.integers(0, 2**16))
def test_matches_world_frame_reference(n: int, k: int, p: int, steps: int, seed: int) -> None:
    """Where the world pose follows the same Euler recurrence x_t = x_{t-1} + R_t v_t dt, the memory is exact."""
    g = torch.Generator().manual_seed(seed)
    kw = {"generator": g, "dtype": torch.float64}
    q, x = random_quat(n, g), torch.zeros(n, 3, dtype=torch.float64)
    pts, mask = torch.randn(n, p, 3, **kw), torch.rand(n, p, generator=g) < 0.8
    state = memory_reset(memory_init(n, k, p, like=pts), torch.ones(n, dtype=torch.bool), pts, mask,
                         torch.zeros(n, dtype=torch.long), q)
    world = [[(pts[i][mask[i]] @ quat_to_matrix(q[i]).T + x[i], 0)] for i in range(n)]  # per robot: (points, t)
    for t in range(1, steps + 1):
        q, v = random_quat(n, g), torch.randn(n, 3, **kw)
        x = x + (quat_to_matrix(q) @ v[..., None]).squeeze(-1) * DT
        new = torch.rand(n, generator=g) < 0.4
        pts, mask = torch.randn(n, p, 3, **kw), torch.rand(n, p, generator=g) < 0.8
        state = memory_step(state, pts, mask, new, q, v, DT)
        for i in range(n):  # naive reference, one robot at a time
            if new[i]:
                world[i] = [(pts[i][mask[i]] @ quat_to_matrix(q[i]).T + x[i], t), *world[i]][:k]
    out, out_mask, out_age = memory_readout(state)
    assert out.shape == (n, k * p, 3) and out_mask.shape == out_age.shape == (n, k * p)
    assert not out[~out_mask].any() and not out_age[~out_mask].any()
    for i in range(n):
        r = quat_to_matrix(q[i])
        for slot in range(k):
            sl = slice(slot * p, (slot + 1) * p)
            if slot >= len(world[i]):
                assert not out_mask[i, sl].any()
                continue
            w, t_scan = world[i][slot]
            torch.testing.assert_close(out[i, sl][out_mask[i, sl]], (w - x[i]) @ r)
            assert (out_age[i, sl][out_mask[i, sl]] == steps - t_scan).all()


def test_reset_only_touches_the_reset_rows() -> None:
    n, k, p = 4, 3, 5
    pts, mask = torch.randn(n, p, 3), torch.ones(n, p, dtype=torch.bool)
    full = memory_reset(memory_init(n, k, p, like=pts), torch.ones(n, dtype=torch.bool), pts, mask,
                        torch.zeros(n, dtype=torch.long), rpy_to_quat(*torch.rand(3, n)))
    for _ in range(3):
        full = memory_step(full, pts, mask, torch.ones(n, dtype=torch.bool), full.q_now, torch.randn(n, 3), DT)
    rows = torch.tensor([True, False, False, True])
    out = memory_reset(full, rows, 2 * pts, mask, torch.zeros(n, dtype=torch.long), full.q_now)
    for a, b in zip(out, full, strict=True):
        assert torch.equal(a[~rows], b[~rows])
    points, m, age = memory_readout(out)
    torch.testing.assert_close(points[rows, :p], 2 * pts[rows])  # R_a^T R_a = I up to rounding
    assert not m[rows, p:].any() and not age[rows].any()


def test_cfg_validation_names_the_field() -> None:
    with pytest.raises(ValueError, match="num_scans"):
        MemoryCfg(num_scans=0)
    with pytest.raises(ValueError, match="dt"):
        MemoryCfg(dt=0.0)


def test_velocity_from_the_input_tensordict_and_missing_key() -> None:
    env = make_env(ExteroceptiveMemory(MemoryCfg(velocity_key="v_hat")))
    td = env.reset().set("action", env.action_spec.rand())
    with pytest.raises(KeyError, match="v_hat"):
        env.step(td.clone())
    env.step(td.set("v_hat", torch.zeros(6, 3)))  # a policy output at t: forward Euler


# --- static MuJoCo terrain, a sensor on a moving body -------------------------------------------------------------
SCENE = """
<mujoco>
  <worldbody>
    <geom type="plane" size="20 20 0.1"/>
    <geom type="box" pos="1.0 0.0 0.1" size="0.2 0.6 0.1"/>
    <geom type="box" pos="1.5 0.7 0.15" size="0.3 0.2 0.15"/>
    <geom type="box" pos="0.9 -0.8 0.05" size="0.3 0.3 0.05" euler="0 0 25"/>
    <geom type="box" pos="2.3 -0.2 0.2" size="0.2 0.6 0.2" euler="0 0 -30"/>
    <body name="robot" mocap="true" pos="0 0 0.35">
      <geom type="box" size="0.2 0.1 0.05" contype="0" conaffinity="0"/>
      <site name="sensor" pos="0.25 0 0.05" euler="0 35 0"/>
    </body>
  </worldbody>
</mujoco>
"""
K, PERIOD, STEPS, SUB = 5, 5, 60, 50          # scans kept, control steps per scan, control steps, fine substeps
V_HEADING = ((0.8, 0.3), (0.8, 0.0))           # heading-frame velocity of the two cases [m/s]
OMEGA = (0.0, 1.0)                             # yaw rate [rad/s]: straight, turning


def wobble(t: float, case: int) -> tuple[float, float]:
    """Roll, pitch [rad] of the turning case (the straight one stays level)."""
    return (0.1 * math.sin(3 * t), 0.08 * math.sin(2 * t)) if case else (0.0, 0.0)


def trajectory() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact poses at the control steps: x [2, T+1, 3], q [2, T+1, 4], body-frame velocity v [2, T+1, 3]."""
    x, q, v = np.zeros((2, STEPS + 1, 3)), np.zeros((2, STEPS + 1, 4)), np.zeros((2, STEPS + 1, 3))
    for c in range(2):
        pos, h = np.array([-0.4, 0.1, 0.35]), DT / SUB
        for t in range(STEPS + 1):
            if t:
                for s in range(SUB):  # midpoint rule on a fine grid, error ~ 1e-8 m
                    yaw = OMEGA[c] * ((t - 1) * DT + (s + 0.5) * h)
                    vx, vy = V_HEADING[c]
                    pos = pos + h * np.array([np.cos(yaw) * vx - np.sin(yaw) * vy, np.sin(yaw) * vx + np.cos(yaw) * vy,
                                              0.0])
            yaw = OMEGA[c] * t * DT
            roll, pitch = wobble(t * DT, c)
            quat = rpy_to_quat(torch.tensor(roll), torch.tensor(pitch), torch.tensor(yaw)).double().numpy()
            r = quat_to_matrix(torch.from_numpy(quat)).numpy()
            vx, vy = V_HEADING[c]
            v_world = np.array([np.cos(yaw) * vx - np.sin(yaw) * vy, np.sin(yaw) * vx + np.cos(yaw) * vy, 0.0])
            x[c, t], q[c, t], v[c, t] = pos, quat, r.T @ v_world
    return x, q, v


def mujoco_scans(x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cast a 12 x 8 ray fan from the sensor at every scan step. World points [2, T+1, P, 3] and hit mask."""
    m = mujoco.MjModel.from_xml_string(SCENE)
    d = mujoco.MjData(m)
    yaw, pitch = np.meshgrid(np.linspace(-0.6, 0.6, 12), np.linspace(-0.35, 0.35, 8), indexing="ij")
    local = np.stack((np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)), -1).reshape(-1, 3)
    n_ray = local.shape[0]
    pts, hit = np.zeros((2, STEPS + 1, n_ray, 3)), np.zeros((2, STEPS + 1, n_ray), dtype=bool)
    robot, site = m.body("robot").id, m.site("sensor").id
    geomid, dist = np.zeros(n_ray, dtype=np.int32), np.zeros(n_ray)
    for c in range(2):
        for t in range(0, STEPS + 1, PERIOD):
            d.mocap_pos[0], d.mocap_quat[0] = x[c, t], q[c, t]
            mujoco.mj_kinematics(m, d)
            origin, rot = d.site_xpos[site].copy(), d.site_xmat[site].reshape(3, 3)
            dirs = local @ rot.T
            mujoco.mj_multiRay(m, d, origin, dirs.reshape(-1), None, 1, robot, geomid, dist, None, n_ray, 6.0)
            hit[c, t] = dist >= 0
            pts[c, t] = np.where(hit[c, t, :, None], origin + dist[:, None] * dirs, 0.0)
    return pts, hit


def memory_errors(sigma: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray, float]:
    """Run the memory core along the trajectory (velocity noise U[-sigma, sigma]^3 per step).

    Returns per-point re-projection errors and ages of every stored point at every step, and the largest age.
    """
    x, q, v = trajectory()
    world, hit = mujoco_scans(x, q)
    g = torch.Generator().manual_seed(seed)
    f = lambda a: torch.from_numpy(np.ascontiguousarray(a)).float()  # noqa: E731
    r = quat_to_matrix(f(q)).numpy()                                           # [2, T+1, 3, 3]
    body = np.einsum("ctji,ctpj->ctpi", r, world - x[:, :, None]) * hit[..., None]  # scans in the body frame
    p = body.shape[2]
    state = memory_init(2, K, p, like=torch.zeros(1))
    state = memory_reset(state, torch.ones(2, dtype=torch.bool), f(body[:, 0]), torch.from_numpy(hit[:, 0]),
                         torch.zeros(2, dtype=torch.long), f(q[:, 0]))
    errors, ages = [], []
    for t in range(1, STEPS + 1):
        v_meas = f(v[:, t]) + sigma * (2 * torch.rand(2, 3, generator=g) - 1)
        new = torch.full((2,), t % PERIOD == 0)
        state = memory_step(state, f(body[:, t]), torch.from_numpy(hit[:, t]), new, f(q[:, t]), v_meas, DT)
        pts, mask, age = (a.numpy() for a in memory_readout(state))
        for slot in range(K):  # ground truth: the world points of that scan in the current body frame
            t_scan = (t // PERIOD - slot) * PERIOD
            if t_scan < 0:
                continue
            want = (world[:, t_scan] - x[:, t, None]) @ r[:, t]                 # [2, P, 3]
            sl = slice(slot * p, (slot + 1) * p)
            ok = hit[:, t_scan]
            assert (mask[:, sl] == ok).all() and (age[:, sl][ok] == t - t_scan).all()
            errors.append(np.linalg.norm(pts[:, sl] - want, axis=-1)[ok])
            ages.append(age[:, sl][ok])
    return np.concatenate(errors), np.concatenate(ages), float(np.concatenate(ages).max())


def euler_bound(age: np.ndarray) -> np.ndarray:
    """|sum_i (integral of v_w over step i) - v_w(t_i) dt| <= age * dt^2/2 * max|dv_w/dt|, |dv_w/dt| = omega |v|."""
    return age * DT**2 / 2 * max(w * math.hypot(*vh) for w, vh in zip(OMEGA, V_HEADING, strict=True))


def test_reprojected_scans_match_mujoco_ground_truth_within_1cm() -> None:
    err, age, max_age = memory_errors(sigma=0.0)
    print(f"\nmemory vs MuJoCo ground truth (straight + turning, K={K}, ages up to {max_age:.0f} steps): "
          f"max {1000 * err.max():.2f} mm, mean {1000 * err.mean():.2f} mm over {err.size} points")
    assert max_age >= (K - 1) * PERIOD + PERIOD - 1   # the oldest slot is K-1 scans + 4 steps old
    assert err.max() < 0.01
    assert (err <= euler_bound(age) + 1e-4).all()


def test_velocity_noise_drift_is_bounded_by_the_integration_window() -> None:
    sigma = 0.1                                         # body-velocity noise of the paper's table [m/s]
    err, age, _ = memory_errors(sigma=sigma, seed=3)
    # Rotation comes from the IMU (exact here), so the error of a point is the position error accumulated since its
    # scan: |sum of age steps of (R dv dt + Euler error)| <= age * dt * sigma * sqrt(3) + euler_bound(age).
    bound = age * DT * sigma * math.sqrt(3) + euler_bound(age) + 1e-4
    for a in (1, 5, 10, 15, 20, 24):
        sel = age == a
        if sel.any():
            print(f"age {a:2d} steps: drift mean {1000 * err[sel].mean():5.2f} mm, max {1000 * err[sel].max():5.2f} mm,"
                  f" bound {1000 * bound[sel].max():5.1f} mm")
    assert (err <= bound).all()


class TestMemoryContract(TransformContract):
    randomizer = False

    def make_transform(self, generator: torch.Generator) -> ExteroceptiveMemory:
        return ExteroceptiveMemory()

    def test_reset_output_is_the_fresh_scan(self) -> None:
        td = make_env(ExteroceptiveMemory()).reset()
        p = td.get(layout.POINTS).shape[1]
        torch.testing.assert_close(td.get("memory_points")[:, :p], td.get(layout.POINTS))
        assert torch.equal(td.get("memory_mask")[:, :p], td.get(layout.POINTS_MASK))
        assert not td.get("memory_mask")[:, p:].any() and not td.get("memory_age").any()
