"""The MuJoCo Warp backend against the ``mujoco.batch`` backend, on Warp's CPU device (issue 7: equivalence).

Both envs of a pair are built from one seed, so they share the model, the randomized physics, the spawn states and
the commands; they are stepped side by side with the same actions for the first 100 control steps (2 s).

Tolerance, asserted on box terrain (flat tiles and stairs are MuJoCo boxes, ``terrain.GROUND_BOX_KINDS``) with
actions a ~ 0.1 N(0, I), randomized physics, camera scans and a partial reset, at every step: joint positions
|q_warp - q_cpu| <= TOL_Q = 1e-3 rad, base positions <= 1e-3 m, the proprio observation <= 1e-3; terminations
identical; rewards within TOL_R = 1e-4 (per step, weights x dt) wherever the robot's contact sensors agree.
Measured (mujoco 4.0.1, mujoco-warp 4.0.0): at most 5.6e-6 rad, 5.7e-6 m, 4e-5 proprio and 1.3e-7 reward, the
float32 (Warp) against float64 (MuJoCo) residual.

Where the two do not agree, and why (measured with this file's scenarios, 4 robots, 100 steps; not asserted):
- The preset's 4 Newton iterations (``PhysicsCfg.iterations``) leave the contact solve unconverged when feet slide
  (after a push); MuJoCo's and MuJoCo Warp's intermediate iterates differ (float32 line search), 1.4e-2 rad after
  100 steps. With 10 iterations both converge and agree to 1.3e-6 rad: the pushed test sets them.
- Heightfield terrain (rough, slopes, pyramid stairs up): MuJoCo Warp keeps only a few of the per-prism contacts of
  a geom-heightfield pair (the deepest, the farthest from it, ...: ``mujoco_warp/_src/collision_convex.py``),
  MuJoCo keeps them all, so forces differ from the first touchdown: 5e-2 rad on a slope tile, 0.5 rad on rough
  ground (where a 1e-6 rad perturbation of MuJoCo itself already grows to 2e-5 and 0.16 rad).
- Vigorous actions (a ~ 0.5 N(0, I)) on boxes, even with a converged solver: ~1e-6 rad until a foot comes within
  ~1e-7 m of a surface, where one simulator makes a contact and the other does not; from there the trajectories
  fork (3e-2 rad after 100 steps with 100 iterations, 5e-2 with the preset's 4).
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

pytest.importorskip("mujoco_warp", reason='MuJoCo Warp is not installed (pip install -e ".[gpu]")')

from dwqpp.envs import layout
from dwqpp.envs.box_slots import select_boxes
from dwqpp.envs.quadruped import QuadrupedCfg, QuadrupedEnv
from dwqpp.envs.randomization import RandomizationCfg
from dwqpp.envs.scene import PhysicsCfg
from dwqpp.envs.terrain import TerrainCfg, single_tile_terrain
from dwqpp.envs.terrain_tiles import TileParams
from dwqpp.envs.warp_backend import WarpBackend

TOL_Q = 1e-3        # joint positions [rad], base position [m]
TOL_R = 1e-4        # reward of one step (weights x dt)
STEPS = 100
FLAT = TerrainCfg(tile_types=("flat",), proportions=(1.0,), num_levels=1, num_cols=2, tile_size=4.0,
                  border_size=1.0, platform_size=1.0)
NO_PUSH = RandomizationCfg(push_vel=0.0)


CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs an NVIDIA GPU (the library's device machine)")


def pair(cfg: QuadrupedCfg, device: str = "cpu", **kw: object) -> tuple[QuadrupedEnv, QuadrupedEnv]:
    """The same env on both backends (warp on ``device``), reset: same seed, same physics, spawns and commands."""
    envs = (QuadrupedEnv(dataclasses.replace(cfg, backend="mujoco"), seed=3, **kw),
            QuadrupedEnv(dataclasses.replace(cfg, backend="warp", warp_device=device), seed=3, **kw))
    for env in envs:
        env.reset()
    assert isinstance(envs[1].sim, WarpBackend)
    assert torch.equal(envs[0].task.physics_params, envs[1].task.physics_params.cpu())   # drawn on the CPU for both
    return envs


def run_side_by_side(envs: tuple[QuadrupedEnv, QuadrupedEnv], *, reset_at: int | None = None) -> dict[str, float]:
    """Step both with the same actions a ~ 0.1 N(0, I); assert equal terminations; return the largest deviations."""
    cpu, wrp = envs
    N = cpu.batch_size[0]
    gen = torch.Generator().manual_seed(0)
    dev = {"q": 0.0, "base": 0.0, "reward": 0.0, "proprio": 0.0}
    for k in range(STEPS):
        if k == reset_at:                      # partial reset of rows 1, 3: set_physics, reset, set_boxes
            mask = (torch.arange(N) % 2 == 1)[:, None]
            for env in envs:
                env.reset(TensorDict({"_reset": mask}, batch_size=[N]))
        td = TensorDict({"action": 0.1 * torch.randn(N, 12, generator=gen)}, batch_size=[N])
        out_c, out_w = cpu._step(td.clone()), wrp._step(td.clone().to(wrp.device)).cpu()
        assert torch.equal(out_c["terminated"], out_w["terminated"]), f"terminations differ at step {k}"
        q_c, q_w = cpu.sim.qpos(), wrp.sim.qpos().cpu()
        dev["proprio"] = max(dev["proprio"], (out_c[layout.PROPRIO] - out_w[layout.PROPRIO]).abs().max().item())
        dev["q"] = max(dev["q"], (q_c[:, cpu.physics.jq] - q_w[:, wrp.physics.jq]).abs().max().item())
        dev["base"] = max(dev["base"], (q_c[:, :3] - q_w[:, :3]).abs().max().item())
        same = ((cpu.sim.sensordata() > 0) == (wrp.sim.sensordata().cpu() > 0)).all(-1)    # [N] contacts agree
        dr = (out_c["reward"] - out_w["reward"])[:, 0].abs()                               # [N]
        dev["reward"] = max(dev["reward"], dr[same].max().item() if same.any() else 0.0)
    return dev


def assert_agree(dev: dict[str, float]) -> None:
    assert dev["q"] <= TOL_Q and dev["base"] <= TOL_Q and dev["proprio"] <= TOL_Q, dev
    assert dev["reward"] <= TOL_R, dev


def test_flat_ground_agrees_with_mujoco_for_100_steps() -> None:
    """Preset physics, randomized parameters, camera scans, a partial reset at step 50 (measured: 1e-6 rad)."""
    cfg = QuadrupedCfg(num_envs=4, terrain=FLAT, camera=True, nthread=1, randomization=NO_PUSH)
    assert_agree(run_side_by_side(pair(cfg), reset_at=50))


def tensors_off(env: QuadrupedEnv) -> list[str]:
    """Names of the env's tensor attributes (and info counters) not on its device."""
    rooms = {"": env, "physics.": env.physics, "task.": env.task, "observe.": env.observe}
    named = {f"{p}{k}": v for p, room in rooms.items() for k, v in vars(room).items() if torch.is_tensor(v)}
    named |= {f"info.{k}": v for k, v in env.task.info.items()}
    return [k for k, v in named.items() if v.device != env.device]


def test_env_tensors_live_on_the_env_device() -> None:
    env = QuadrupedEnv(QuadrupedCfg(num_envs=2, terrain=FLAT, nthread=1, backend="warp"), seed=0)
    assert env.device == torch.device("cpu") and tensors_off(env) == []


@CUDA
def test_cuda_env_keeps_its_state_on_the_gpu_and_agrees_with_mujoco() -> None:
    """The flat-ground scenario with the warp backend on the GPU (device machine only): every env tensor, the
    observations and the rewards on CUDA, the same tolerance against ``mujoco.batch`` as Warp's CPU device."""
    cfg = QuadrupedCfg(num_envs=4, terrain=FLAT, camera=True, nthread=1, randomization=NO_PUSH)
    envs = pair(cfg, device="cuda")
    assert envs[1].device.type == "cuda" and tensors_off(envs[1]) == []
    check_env_specs(QuadrupedEnv(dataclasses.replace(cfg, backend="warp", warp_device="cuda"), seed=0))
    assert_agree(run_side_by_side(envs, reset_at=50))


def test_pushed_robots_agree_with_a_converged_solver() -> None:
    """Pushes every 0.5 s (set_qvel) with 10 Newton iterations (measured: 1.3e-6 rad; 4 iterations: 1.4e-2)."""
    cfg = QuadrupedCfg(num_envs=4, terrain=FLAT, camera=False, nthread=1, physics=PhysicsCfg(iterations=10),
                       randomization=RandomizationCfg(push_interval_s=0.5))
    assert_agree(run_side_by_side(pair(cfg)))


def stairs_pair() -> tuple[tuple[QuadrupedEnv, QuadrupedEnv], np.ndarray]:
    """Robots on the ground and on three 0.2 m stair treads (0.8 m deep: all four feet on one box top)."""
    tile = TileParams(kind="linear_stairs", step_rise=0.2, step_run=0.8, num_steps=3)
    terrain = single_tile_terrain(tile, rng=np.random.default_rng(0))
    cfg = QuadrupedCfg(num_envs=4, camera=False, curriculum=False, nthread=1, randomization=NO_PUSH)
    envs = pair(cfg, terrain=terrain)
    cx, cy, _ = (float(v) for v in terrain.tile_origins[0, 0])
    for env in envs:
        qpos = env.sim.qpos().clone()
        qpos[:, 0] = torch.tensor([cx, cx + 1.4, cx + 2.2, cx + 3.0])          # first edge at cx + 1 m
        qpos[:, 1] = cy
        qpos[:, 2] = env.terrain_height(qpos[:, :2]) + env.cfg.robot.spawn_height
        env.teleport(torch.arange(4), qpos)
    return envs, np.array([cx, cy])


def test_robots_on_stair_boxes_agree_with_mujoco_for_100_steps() -> None:
    """Treads are per-robot box slots (set_boxes; measured: 6e-6 rad)."""
    envs, _ = stairs_pair()
    assert_agree(run_side_by_side(envs))


def test_nonfinite_world_is_flagged_and_restored_like_mujoco() -> None:
    cfg = QuadrupedCfg(num_envs=4, terrain=FLAT, camera=False, nthread=1, randomization=NO_PUSH)
    envs = pair(cfg)
    for env in envs:
        qvel = env.sim.qvel()[2:3].clone()
        qvel[0, 6] = float("nan")
        env.sim.set_qvel(torch.tensor([2]), qvel)
    zero = TensorDict({"action": torch.zeros(4, 12)}, batch_size=[4])
    out_c, out_w = (env._step(zero.clone()) for env in envs)
    assert out_w["terminated"][:, 0].tolist() == out_c["terminated"][:, 0].tolist() == [False, False, True, False]
    assert envs[1].task.info["nonfinite_resets"].tolist() == [0.0, 0.0, 1.0, 0.0]
    assert torch.isfinite(envs[1].sim.qpos()).all() and torch.isfinite(envs[1].sim.qvel()).all()
    for key, val in out_w.items(True, True):
        if val.is_floating_point():
            assert torch.isfinite(val).all(), key
    keep = torch.tensor([0, 1, 3])                     # the other worlds did not notice
    assert (envs[0].sim.qpos()[keep] - envs[1].sim.qpos()[keep]).abs().max() <= TOL_Q


def test_reset_and_set_physics_of_one_world_leave_the_others_bitwise_unchanged() -> None:
    """mjw.forward / mjw.set_const run on every world: the untouched worlds' trajectories must not notice."""
    cfg = QuadrupedCfg(num_envs=4, terrain=FLAT, camera=False, nthread=1, randomization=NO_PUSH)
    env = QuadrupedEnv(cfg, seed=0)
    env.reset()
    ids = torch.arange(4)

    def twin() -> WarpBackend:
        sim = WarpBackend(env.model, env.index, 4, cfg.physics.substeps, cfg.robot.kp, cfg.robot.kd)
        sim.set_physics(ids, env.task.physics_params)
        sim.reset(ids, env.sim.qpos(), env.sim.qvel())
        c, h, _ = select_boxes(env.physics.boxes, env.sim.qpos()[:, :2], cfg.box_slots.window, cfg.box_slots.slots)
        sim.set_boxes(ids, c, h)
        return sim

    a, b = twin(), twin()
    gen = torch.Generator().manual_seed(0)
    for k in range(30):
        targets = env.physics.q0 + 0.025 * torch.randn(4, 12, generator=gen)
        if k == 10:
            one = torch.tensor([1])
            b.set_physics(one, env.task.physics_params[1:2] * 1.05)
            b.reset(one, b.qpos()[1:2], b.qvel()[1:2])
        q_a, _, _ = a.step(targets)
        q_b, _, _ = b.step(targets)
    keep = torch.tensor([0, 2, 3])
    assert torch.equal(q_a[keep], q_b[keep])
    assert not torch.equal(q_a[1], q_b[1])


def test_cast_rays_match_mujoco_on_stairs() -> None:
    """mjw.rays against the terrain group agrees with mujoco.batch's rays (vertical rays over the treads)."""
    (cpu, wrp), (cx, cy) = stairs_pair()
    ids = torch.tensor([1, 3])
    xy = torch.stack(torch.meshgrid(torch.linspace(-1.0, 4.0, 11), torch.linspace(-0.5, 0.5, 3), indexing="ij"), -1)
    origins = torch.zeros(2, 33, 3)
    origins[..., :2] = torch.tensor([cx, cy]) + xy.reshape(1, 33, 2)
    origins[..., 2] = 2.0
    dirs = torch.tensor([0.0, 0.0, -1.0]).expand(2, 33, 3)
    d_c, d_w = cpu.sim.cast_rays(ids, origins, dirs), wrp.sim.cast_rays(ids, origins, dirs)
    assert d_w.shape == (2, 33) and (d_c > 0).all()
    assert (d_c - d_w).abs().max() <= 1e-4, (d_c - d_w).abs().max()


def test_check_env_specs_with_the_warp_backend() -> None:
    """The TorchRL contract (reset, rollout, specs) holds with the warp backend and the camera on."""
    check_env_specs(QuadrupedEnv(QuadrupedCfg(num_envs=4, terrain=FLAT, nthread=1, backend="warp"), seed=0))


def test_backend_field_is_validated_and_missing_warp_is_explained(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(ValueError, match="backend"):
        QuadrupedCfg(backend="isaac")
    with pytest.raises(ValueError, match="warp_device"):
        QuadrupedCfg(backend="warp", warp_device="gpu0")
    with pytest.raises(ValueError, match="needs backend='warp'"):
        QuadrupedCfg(backend="mujoco", warp_device="cuda")
    assert QuadrupedCfg(backend="warp", warp_device="cuda:1").device == torch.device("cuda:1")
    monkeypatch.setitem(sys.modules, "mujoco_warp", None)         # import mujoco_warp now raises ImportError
    with pytest.raises(ImportError, match=r'pip install -e "\.\[gpu\]"'):
        QuadrupedEnv(QuadrupedCfg(num_envs=1, terrain=FLAT, camera=False, backend="warp"))
