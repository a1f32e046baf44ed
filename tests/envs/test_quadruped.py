"""Contract and behaviour tests of the batched quadruped env (issue: simulation core)."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from dwqpp.envs import layout
from dwqpp.envs import rewards as R
from dwqpp.envs.quadruped import QuadrupedCfg, QuadrupedEnv
from dwqpp.envs.randomization import RandomizationCfg, physics_extremes
from dwqpp.envs.terrain import TerrainCfg, single_tile_terrain
from dwqpp.envs.terrain_tiles import TileParams

SMALL = TerrainCfg(num_levels=2, num_cols=8, tile_size=4.0, border_size=1.0, platform_size=1.0)


def small_env(n: int = 8, seed: int = 0, **kw: object) -> QuadrupedEnv:
    return QuadrupedEnv(QuadrupedCfg(num_envs=n, terrain=SMALL, nthread=1, **kw), seed=seed)


@pytest.mark.parametrize("camera", [True, False])
def test_check_env_specs(camera: bool) -> None:
    check_env_specs(small_env(camera=camera))


def test_partial_reset_touches_only_masked_rows() -> None:
    env = small_env(6)
    td = env.reset()
    for _ in range(10):
        td = env.rand_step(td)
        td = td["next"]
    steps_before = env.task.episode_step.clone()
    qpos_before = env.sim.qpos().clone()
    mask = torch.tensor([True, False, True, False, False, False])[:, None]
    out = env.reset(TensorDict({"_reset": mask}, batch_size=[6]))
    assert out.batch_size == torch.Size([6])
    assert (env.task.episode_step[mask[:, 0]] == 0).all()
    assert torch.equal(env.task.episode_step[~mask[:, 0]], steps_before[~mask[:, 0]])
    assert torch.equal(env.sim.qpos()[~mask[:, 0]], qpos_before[~mask[:, 0]])
    check_env_specs(env)      # and the specs still hold after a partial reset


def test_readouts_are_float32_copies_and_never_wrap_a_read_only_array(monkeypatch: pytest.MonkeyPatch) -> None:
    """torch.from_numpy on Batch.bind's read-only views warns (once per process, so the wrapped arrays are checked
    instead of the warning)."""
    env = small_env(2)
    wrapped: list[bool] = []
    from_numpy = torch.from_numpy

    def checked(a: np.ndarray) -> torch.Tensor:
        wrapped.append(a.flags.writeable)
        return from_numpy(a)

    monkeypatch.setattr(torch, "from_numpy", checked)
    td = env.reset()
    env.rand_step(td)
    outs = [env.sim.qpos(), env.sim.qvel(), env.sim.site_pos(), env.sim.body_pos(), env.sim.sensordata(),
            env.sim.actuator_force(), env.sim.site_mat(0)]
    assert wrapped and all(wrapped)
    assert all(t.dtype == torch.float32 for t in outs)
    xpos = env.sim.body_pos()
    xpos += 1.0                                              # a copy: writing it leaves the simulation alone
    assert not torch.equal(env.sim.body_pos(), xpos)


def test_zero_action_stands_at_every_randomization_extreme() -> None:
    """Default pose under PD: all 2^8 corners of the randomization box stand for 5 s on flat ground."""
    rnd = RandomizationCfg(push_vel=0.0)
    flat = TerrainCfg(tile_types=("flat",), proportions=(1.0,), num_levels=1, num_cols=2, tile_size=4.0,
                      border_size=1.0, platform_size=1.0)
    corners = physics_extremes(rnd)                                                    # [256, 8]
    n = corners.shape[0]
    env = QuadrupedEnv(QuadrupedCfg(num_envs=n, terrain=flat, randomization=rnd, camera=False, curriculum=False,
                                    episode_length_s=60.0), seed=1)
    env.reset()
    ids = torch.arange(n)
    env.task.physics_params[:] = corners
    env.sim.set_physics(ids, corners)
    zero = TensorDict({"action": torch.zeros(n, 12)}, batch_size=[n])
    fell = torch.zeros(n, dtype=torch.bool)
    min_h = torch.full((n,), 1.0)
    for _ in range(250):                                                                # 5 s at 50 Hz
        out = env._step(zero)
        fell |= out["terminated"][:, 0]
        min_h = torch.minimum(min_h, env.sim.qpos()[:, 2])
    assert not fell.any(), f"{int(fell.sum())} robots fell"
    assert min_h.min() > 0.15, f"lowest base height {min_h.min():.3f} m"
    assert env.task.info["nonfinite_resets"].sum() == 0


def test_height_scan_reproduces_staircase_within_1cm() -> None:
    """On a staircase tile the 187-point height scan matches MuJoCo's own vertical ray casts to 1 cm."""
    tile = TileParams(kind="linear_stairs", step_rise=0.17, step_run=0.3, num_steps=8)
    terrain = single_tile_terrain(tile, rng=np.random.default_rng(0))
    cfg = QuadrupedCfg(num_envs=4, camera=False, curriculum=False, nthread=1, box_slots=None)   # every box in the model
    env = QuadrupedEnv(cfg, terrain=terrain, seed=0)
    td = env.reset()
    # put the robots on the flight at several places: the scan then straddles stair edges. 1 mm off the 0.1 m
    # lattice of the edges: a point exactly on a riser has two heights, and MuJoCo's ray picks either by rounding
    qpos = env.sim.qpos().clone()
    cx, cy, _ = (float(v) for v in terrain.tile_origins[0, 0])
    qpos[:, 0] = torch.tensor([cx + 1.001, cx + 1.43, cx + 2.07, cx + 2.599])
    qpos[:, 1] = cy
    qpos[:, 2] = env.terrain_height(qpos[:, :2]) + 0.35
    env.teleport(torch.arange(4), qpos)
    q, qd = env.sim.qpos(), env.sim.qvel()
    td = env.observe(q[:, None].expand(-1, 4, -1), qd[:, None].expand(-1, 4, -1))    # observe the new poses
    scan = td[layout.HEIGHT_SCAN] + env.sim.qpos()[:, 2:3]                             # world heights [4, 187]
    data = mujoco.MjData(env.model)
    mujoco.mj_forward(env.model, data)
    geomgroup = np.zeros(6, dtype=np.uint8)
    geomgroup[0] = 1
    yaw = torch.tensor([float(mujoco_yaw(q)) for q in env.sim.qpos()[:, 3:7]])
    gid = np.zeros(1, dtype=np.int32)
    err = []
    for i in range(4):
        c, s = np.cos(yaw[i]), np.sin(yaw[i])
        for k, (ox, oy) in enumerate(env.observe.scan_xy.numpy()):
            x = float(qpos[i, 0] + c * ox - s * oy)
            y = float(qpos[i, 1] + s * ox + c * oy)
            d = mujoco.mj_ray(env.model, data, np.array([x, y, 5.0]), np.array([0, 0, -1.0]), geomgroup, 1, -1, gid)
            err.append(abs((5.0 - d) - float(scan[i, k])))
    err = np.array(err)
    assert err.max() < 0.01, f"max height-scan error {err.max():.4f} m"


def mujoco_yaw(q: torch.Tensor) -> float:
    w, x, y, z = q.tolist()
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def test_same_seed_same_observations_for_1000_steps() -> None:
    def rollout(seed: int, steps: int = 1000) -> list[torch.Tensor]:
        env = small_env(4, seed=seed)
        torch_gen = torch.Generator().manual_seed(seed)
        td = env.reset()
        obs = []
        for _ in range(steps):
            td["action"] = 0.5 * torch.randn(4, 12, generator=torch_gen)
            td = env.step(td)
            obs.append(torch.cat([td["next", layout.PROPRIO], td["next", layout.POINTS].flatten(1)], -1))
            td = td["next"]
            done = td["done"]
            if done.any():
                td = env.reset(td.set("_reset", done))
        return obs

    a, b = rollout(3), rollout(3)
    assert all(torch.equal(x, y) for x, y in zip(a, b, strict=True))
    c = rollout(4, steps=len(a) // 10)
    assert not torch.equal(a[len(c) - 1], c[-1])      # another seed, another trajectory


def test_nonfinite_robot_is_reset_alone_and_counted() -> None:
    env = small_env(4, camera=False)
    td = env.reset()
    td = env.rand_step(td)["next"]
    qvel = env.sim.qvel().clone()
    qvel[2, 6] = float("nan")
    env.sim.set_qvel(torch.tensor([2]), qvel[2:3])
    out = env._step(TensorDict({"action": torch.zeros(4, 12)}, batch_size=[4]))
    assert out["terminated"][:, 0].tolist() == [False, False, True, False]
    assert env.task.info["nonfinite_resets"].tolist() == [0.0, 0.0, 1.0, 0.0]
    assert out["reward"][2, 0] == 0.0
    for key, val in out.items(True, True):
        if val.is_floating_point():
            assert torch.isfinite(val).all(), key
    # a non-finite action is treated the same way
    act = torch.zeros(4, 12)
    act[1, 0] = float("inf")
    out = env._step(TensorDict({"action": act}, batch_size=[4]))
    assert out["terminated"][1, 0] and env.task.info["nonfinite_resets"][1] == 1.0


def test_runaway_actions_are_clamped_before_the_robot_and_the_costs_and_counted() -> None:
    """A 1e4 action (a run's runaway policy) reaches the PD targets, the action-rate cost and the observed last
    action as +-action_clip, and the share of clamped joints is reported; an action inside the bound is untouched."""
    costs = {}
    for clip in (10.0, 0.0):
        env = small_env(2, camera=False, action_clip=clip)
        env.reset()
        act = torch.zeros(2, 12)
        act[0, :3] = torch.tensor([1e4, -1e4, 3.0])
        out = env._step(TensorDict({"action": act}, batch_size=[2]))
        if clip:
            assert env.task.actions[0, :3].tolist() == [10.0, -10.0, 3.0] and env.task.actions[1].eq(0).all()
            assert env.task.info["action_clipped"].tolist() == pytest.approx([2 / 12, 0.0])
            assert out["proprio"][0, 33:36].tolist() == pytest.approx([10.0, -10.0, 3.0])      # last action, clamped
        else:
            assert env.task.actions[0, 0] == 1e4 and env.task.info["action_clipped"].eq(0).all()
        costs[clip] = float(R.cost_action_rate(env.task.actions, env.task.last_actions)[0])
    assert costs[10.0] == pytest.approx(10.0**2 * 2 + 3.0**2) and costs[0.0] == pytest.approx(2e8 + 9.0)


@pytest.mark.parametrize(
    ("field", "value"),
    [("num_envs", 0), ("episode_length_s", 0.0), ("max_tilt", 5.0), ("max_init_level", 99), ("action_clip", 0.5),
     ("spawn_joint_noise", -0.1)],
)
def test_invalid_config_names_the_field(field: str, value: object) -> None:
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(QuadrupedCfg(), **{field: value})


def test_spawn_joint_noise_spreads_the_start_pose_and_zero_keeps_it_exact() -> None:
    exact, noisy = small_env(64), small_env(64, spawn_joint_noise=0.05)
    exact.reset()
    noisy.reset()
    q0 = exact.physics.q0
    assert torch.equal(exact.sim.qpos()[:, exact.physics.jq], q0.expand(64, -1))
    dq = noisy.sim.qpos()[:, noisy.physics.jq] - q0                              # [64, 12]
    assert dq.std().item() == pytest.approx(0.05, rel=0.1) and dq.mean().abs().item() < 0.01
    # the spawn points, drawn before, are those of the exact start
    assert torch.equal(noisy.sim.qpos()[:, :2], exact.sim.qpos()[:, :2])


def test_invalid_nested_config_names_the_field() -> None:
    with pytest.raises(ValueError, match="friction"):
        RandomizationCfg(friction=(1.0, 0.5))


def test_trunk_head_thigh_and_calf_contacts_register() -> None:
    """The lean collision settings still see every body part that ends an episode or is counted in evaluation."""
    flat = TerrainCfg(tile_types=("flat",), proportions=(1.0,), num_levels=1, num_cols=1, tile_size=4.0,
                      border_size=1.0, platform_size=1.0)
    env = QuadrupedEnv(QuadrupedCfg(num_envs=3, terrain=flat, camera=False, curriculum=False, nthread=1,
                                    randomization=RandomizationCfg(enabled=False, push_vel=0.0)), seed=0)
    env.reset()
    qpos = env.sim.qpos().clone()
    jq = env.physics.jq
    qpos[0, 2] = 0.04                                  # lying on the belly, legs spread out sideways
    qpos[0, jq] = torch.tensor([0.8, 0.0, -0.9, -0.8, 0.0, -0.9] * 2)
    qpos[1, 2] = 0.06                                  # kneeling: folded legs, thighs and calves on the ground
    qpos[1, jq] = torch.tensor([0.0, 1.2, -2.7] * 4)
    qpos[2, 2] = 0.04                                  # upside down
    qpos[2, 3:7] = torch.tensor([0.0, 1.0, 0.0, 0.0])
    env.sim.reset(torch.arange(3), qpos, torch.zeros(3, env.model.nv))
    out = env._step(TensorDict({"action": torch.zeros(3, 12)}, batch_size=[3]))
    sd = env.sim.sensordata()
    assert (sd[0, env.index.sensor_trunk] > 0).any() and out["terminated"][0, 0]
    assert (sd[1, env.index.sensor_calf] > 0).all() and (sd[1, env.index.sensor_thigh] > 0).all()
    assert env.task.info["calf_collisions"][1] >= 2
    assert (sd[2, env.index.sensor_trunk] > 0).any() and out["terminated"][2, 0]


def test_fall_penalty_is_paid_once_by_the_fallen_robot_only() -> None:
    from dwqpp.envs.rewards import RewardCfg

    outs = []
    for w in (0.0, -200.0):
        env = small_env(4, camera=False, max_tilt=0.1, rewards=RewardCfg(termination=w))
        env.reset()
        qvel = env.sim.qvel().clone()
        qvel[1, 3] = 30.0                                       # roll rate: robot 1 tilts past max_tilt in one step
        env.sim.set_qvel(torch.tensor([1]), qvel[1:2])
        outs.append(env._step(TensorDict({"action": torch.zeros(4, 12)}, batch_size=[4])))
    assert outs[1]["terminated"][:, 0].tolist() == [False, True, False, False]
    diff = (outs[1]["reward"] - outs[0]["reward"])[:, 0]
    assert torch.allclose(diff, torch.tensor([0.0, -200.0 * 0.02, 0.0, 0.0]), atol=1e-6)


def test_reward_term_means_add_up_to_the_reward() -> None:
    """pop_reward_terms: the per-term means of the weighted terms sum to the mean step reward (no falls, unclipped)."""
    env = small_env(6, camera=False, rewards=R.RewardCfg(only_positive=False))
    td = env.reset()
    rewards = []
    for _ in range(3):
        td["action"] = 0.1 * torch.randn(6, 12)
        td = env.step(td)
        assert not td["next", "terminated"].any()
        rewards.append(td["next", "reward"].mean())
        td = td["next"]
    terms = env.pop_reward_terms()
    assert set(terms) == set(env.reward_term_names)
    assert abs(sum(terms.values()) - float(torch.stack(rewards).mean())) < 1e-6
    assert all(math.isnan(v) for v in env.pop_reward_terms().values())   # reset by the call


def test_feet_air_excess_term_charges_feet_held_up_while_commanded_to_move() -> None:
    """Two robots dropped from 0.3 m above their start (all feet in the air for several steps), one commanded to
    walk, one to stand: the env's weighted term is cost_feet_air_excess of its own air times and commands, and
    only the walking robot pays."""
    w, limit = -1.0, 0.03
    env = small_env(2, camera=False, rewards=R.RewardCfg(feet_air_excess=w, feet_air_limit=limit,
                                                         only_positive=False))
    env.reset()
    qpos, qvel = env.sim.qpos().clone(), torch.zeros_like(env.sim.qvel())
    qpos[:, 2] += 0.3
    env.sim.reset(torch.arange(2), qpos, qvel)
    env.task.commands[:] = torch.tensor([[0.8, 0.0, 0.0], [0.0, 0.0, 0.0]])
    env.pop_reward_terms()
    expected = []
    for _ in range(5):
        env._step(TensorDict({"action": torch.zeros(2, 12)}, batch_size=[2]))
        expected.append(R.cost_feet_air_excess(env.task.air_time, torch.tensor([True, False]), limit))   # [2]
    assert env.task.air_time[0].min() > limit                                     # the feet were up long enough
    want = w * env.dt * torch.stack(expected).mean(0)                        # [2] per robot, x dt
    assert want[0] < 0 and want[1] == 0
    assert abs(env.pop_reward_terms()["feet_air_excess"] - float(want.mean())) < 1e-7


def test_curriculum_asks_for_the_distance_of_the_time_an_episode_was_allotted() -> None:
    """The first episodes begin at a random step (staggered time-outs): a robot that walked its command over the
    shorter episode it was given keeps its level; one that walked as little over a full episode is demoted."""
    env = small_env(4)
    env.reset()
    steps = env.cfg.max_episode_steps
    one_second = round(1.0 / env.dt)
    env.task.levels[:] = 1
    env.task.episode_start[:] = torch.tensor([0, steps - one_second, 0, steps - one_second])
    env.task.commands[:] = torch.tensor([1.0, 0.0, 0.0])                       # 1 m/s forward
    walked = torch.tensor([[1.0, 0.0], [1.0, 0.0], [0.2, 0.0], [0.2, 0.0]])
    env.task.start_xy[:] = env.sim.qpos()[:, :2] - walked                       # 1 m, 1 m, 0.2 m, 0.2 m from the start
    env.task.reset(torch.arange(4))
    # asked 20 m -> 1 m < 10 demoted; asked 1 m -> 1 m >= 0.5 kept; 0.2 m < 0.5 demoted either way
    assert env.task.levels.tolist() == [0, 1, 0, 0]
    assert (env.task.episode_start == 0).all()                                  # later episodes get the whole time
