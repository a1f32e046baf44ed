"""The numpy runtime state against the training transforms on a recorded stream, and importable without torch."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from dwqpp import keys
from dwqpp.deploy import ExteroceptiveMemoryNp, ProprioHistoryNp, proprio_observation, quat_to_matrix
from dwqpp.envs.quadruped import QuadrupedEnv
from dwqpp.envs.rotations import quat_to_matrix as quat_to_matrix_torch
from dwqpp.training.build import make_env
from dwqpp.training.presets import smoke_preset
from dwqpp.transforms.base import set_evaluation

ROOT = Path(__file__).resolve().parents[2]


@settings(max_examples=30, deadline=None)
@given(q=st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: sum(x * x for x in q) > 1e-3))
def test_quat_to_matrix_matches_the_training_one(q: list[float]) -> None:
    a = quat_to_matrix(np.array(q, np.float32))
    np.testing.assert_allclose(a, quat_to_matrix_torch(torch.tensor(q)).numpy(), atol=1e-6)
    np.testing.assert_allclose(a @ a.T, np.eye(3), atol=1e-5)


def test_history_and_memory_equal_the_transforms_on_a_recorded_stream() -> None:
    """60 control steps of the training pipeline (evaluation mode, pushes on, 6 scans per robot, partial resets): the
    numpy memory fed the same streams (IMU quaternion, the velocity the transform integrated, the scans at scan_age 0)
    and the numpy history fed ``proprio`` give the transforms' outputs to 1e-5."""
    cfg = smoke_preset()
    rnd = dataclasses.replace(cfg.env.randomization, push_interval_s=0.3)      # pushes move the bodies
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, num_envs=4, nthread=1, randomization=rnd))
    env = make_env(cfg, seed=3)
    set_evaluation(env)
    td = env.reset()
    K, H = cfg.obs.memory.num_scans, cfg.obs.history.length
    mem, hist = ExteroceptiveMemoryNp(K, cfg.env.physics.control_dt), ProprioHistoryNp(H)
    mem.reset(td[keys.POINTS].numpy(), td[keys.POINTS_MASK].numpy(), td[keys.IMU_QUAT].numpy(),
              td[keys.SCAN_AGE].numpy().astype(np.float32))
    hist.reset(td[keys.PROPRIO].numpy())
    gen = torch.Generator().manual_seed(0)
    scans = 0
    resets = 0
    for _ in range(60):
        td["action"] = 0.3 * torch.randn(4, 12, generator=gen)
        out, td_next = env.step_and_maybe_reset(td)
        nxt = out["next"]
        new = nxt[keys.SCAN_AGE].numpy() == 0
        scans += int(new.sum())
        mem.step(nxt[keys.IMU_QUAT].numpy(), nxt[keys.BASE_LIN_VEL].numpy(), nxt[keys.POINTS].numpy(),
                 nxt[keys.POINTS_MASK].numpy(), new)               # no policy: the transform's fallback velocity
        _same(mem, hist.push(nxt[keys.PROPRIO].numpy()), nxt)
        done = nxt["done"][:, 0].numpy()
        if done.any():                                              # partial resets (the first episodes' time-outs
            resets += int(done.sum())                               # are staggered)
            mem.reset(td_next[keys.POINTS].numpy(), td_next[keys.POINTS_MASK].numpy(), td_next[keys.IMU_QUAT].numpy(),
                      td_next[keys.SCAN_AGE].numpy().astype(np.float32), rows=done)
            _same(mem, hist.reset(td_next[keys.PROPRIO].numpy(), rows=done), td_next)
        td = td_next
    assert resets >= 1
    assert scans >= 4 * 5                                           # 10 Hz scans over 1.2 s
    assert np.abs(mem.p).max() > 1e-3                                 # the bodies moved since their last scan


def _same(mem: ExteroceptiveMemoryNp, history: np.ndarray, td) -> None:
    pts, mask, age = mem.readout()
    np.testing.assert_array_equal(mask, td[keys.MEMORY_MASK].numpy())
    np.testing.assert_allclose(pts, td[keys.MEMORY_POINTS].numpy(), atol=1e-5)
    np.testing.assert_allclose(age, td[keys.MEMORY_AGE].numpy(), atol=1e-5)
    np.testing.assert_allclose(history, td[keys.PROPRIO_HISTORY].numpy(), atol=1e-6)


def test_proprio_observation_from_raw_sensors_equals_the_env() -> None:
    cfg = smoke_preset()
    env = QuadrupedEnv(dataclasses.replace(cfg.env, num_envs=3, nthread=1), seed=1)
    td = env.reset()
    gen = torch.Generator().manual_seed(1)
    for _ in range(5):
        td["action"] = 0.5 * torch.randn(3, 12, generator=gen)
        td = env.step(td)["next"]
    qpos, qvel, ph = env.sim.qpos(), env.sim.qvel(), env.physics
    o = proprio_observation(qvel[:, 3:6].numpy(), qpos[:, 3:7].numpy(), env.task.commands.numpy(),
                            qpos[:, ph.jq].numpy(), qvel[:, ph.jv].numpy(), env.task.actions.numpy(), ph.q0.numpy())
    np.testing.assert_allclose(o, td[keys.PROPRIO].numpy(), atol=1e-5)


def test_partial_reset_and_errors() -> None:
    mem, hist = ExteroceptiveMemoryNp(2, 0.02), ProprioHistoryNp(3)
    pts, mask, q = np.ones((2, 4, 3), np.float32), np.ones((2, 4), bool), np.tile([1.0, 0, 0, 0], (2, 1))
    with pytest.raises(RuntimeError, match="before reset"):
        mem.step(q, np.zeros((2, 3)))
    mem.reset(pts, mask, q)
    mem.step(q, np.ones((2, 3), np.float32))                                       # 2 cm along each axis
    mem.reset(2 * pts, mask, q, rows=np.array([True, False]))
    out, m, _ = mem.readout()
    np.testing.assert_allclose(out[0, :4], 2.0)                                    # restarted from its scan
    np.testing.assert_allclose(out[1, :4], 1.0 - 0.02, atol=1e-6)                 # moved 2 cm, points 2 cm nearer
    assert not m[0, 4:].any()                                                      # the second slot is empty
    h = hist.reset(np.zeros((2, 5), np.float32))
    h = hist.push(np.ones((2, 5), np.float32))
    assert h.shape == (2, 3, 5) and h[:, -1].min() == 1.0 and h[:, 0].max() == 0.0
    with pytest.raises(ValueError, match="num_scans"):
        ExteroceptiveMemoryNp(0)


def test_deploy_imports_without_torch() -> None:
    code = ("import sys; sys.modules['torch'] = None; sys.modules['torchrl'] = None; sys.modules['tensordict'] = None\n"
            "import numpy as np, dwqpp.deploy as d\n"
            "m = d.ExteroceptiveMemoryNp(); m.reset(np.zeros((1, 4, 3), np.float32), np.ones((1, 4), bool),"
            " np.array([[1.0, 0, 0, 0]], np.float32)); print(m.readout()[0].shape)")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == "(1, 20, 3)"
