"""Each evaluation metric on a scripted case whose answer is known."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from tensordict import TensorDictBase

from dwqpp.envs.quadruped import QuadrupedCfg
from dwqpp.evaluation import metrics as M
from dwqpp.evaluation import scenarios as S
from dwqpp.evaluation.runner import run_scenario, scenario_env, summarize
from dwqpp.training.config import TrainCfg, blind

CFG = blind(dataclasses.replace(TrainCfg(), env=QuadrupedCfg(num_envs=4, nthread=1)))


def zero_policy(td: TensorDictBase) -> TensorDictBase:
    td["action"] = torch.zeros(td.batch_size[0], 12)
    return td


def test_pure_metrics_hand_cases() -> None:
    term = torch.tensor([[0, 0], [0, 1], [0, 1], [0, 0]], dtype=torch.bool)     # [T=4, N=2]: robot 1 falls at t=1
    assert M.first_true(term).tolist() == [4, 1]
    assert M.fell(term).tolist() == [False, True]
    x = torch.tensor([[0.0, 0.0], [1.0, 2.0], [2.0, 2.0], [3.0, 3.0]])
    assert M.reached_goal(x, term, goal_x=2.0, within_steps=4).tolist() == [True, False]   # robot 1 fell first
    assert M.reached_goal(x, term, goal_x=2.0, within_steps=2).tolist() == [False, False]  # robot 0 too late
    assert M.value_at_end(x, term).tolist() == [3.0, 2.0]
    cmd = torch.ones(4, 2, 2)
    v = torch.zeros(4, 2, 2)
    assert torch.allclose(M.tracking_error(cmd, v, term), torch.full((2,), 2**0.5))


def test_goal_time_and_stall_share_hand_cases() -> None:
    term = torch.tensor([[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 0]], dtype=torch.bool)   # [T=4, N=3]: robot 1 falls
    x = torch.tensor([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [2.0, 2.0, 0.5], [3.0, 3.0, 0.5]])
    t = M.goal_time(x, term, goal_x=2.0, dt=0.5)
    assert t.tolist() == [1.5, float("inf"), float("inf")]       # crossed at index 2 = after 3 steps; 1 fell; 2 never
    v = torch.tensor([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.05, 0.0, 0.0], [1.0, 0.0, 0.0]])
    share = M.stall_share(v, x, term, x_from=1.0, x_to=3.0)
    # robot 0 is on [1, 3) at t = 1, 2 (v 0.5, 0.05): half stalled; robot 1 at t = 1 only (its fall step), v 0; robot
    # 2 never reaches x = 1: nan
    assert share[:2].tolist() == [0.5, 1.0] and share[2].isnan()


def test_stalled_at_riser_hand_case() -> None:
    """The stall_share case's records, two feet: robot 0 stalls at t = 2 with both feet at a riser, robot 1 stalls
    at t = 1 (its fall step) with no foot at one and is past its fall at t = 2, robot 2 never reaches the course."""
    term = torch.tensor([[0, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 0]], dtype=torch.bool)   # [T=4, N=3]
    x = torch.tensor([[0.0, 0.0, 0.0], [1.0, 2.0, 0.5], [2.0, 2.0, 0.5], [3.0, 3.0, 0.5]])
    v = torch.tensor([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.05, 0.0, 0.0], [1.0, 0.0, 0.0]])
    at = torch.zeros(4, 3, 2, dtype=torch.bool)                                        # [T, N, F]
    at[2, 0] = True                                                                    # robot 0's stalled step
    at[1, 0, 0] = True                                                                 # robot 0 moving: not counted
    at[2, 1] = True                                                                    # robot 1 after its fall
    at[0, 1, 0] = True                                                                 # before the course
    share, feet = M.stalled_at_riser(at, v, x, term, x_from=1.0, x_to=3.0)
    assert share[:2].tolist() == [1.0, 0.0] and share[2].isnan()
    assert feet[:2].tolist() == [[1.0, 1.0], [0.0, 0.0]] and feet[2].isnan().all()    # the step counts per foot
    moving = torch.ones(4, 3)                                                          # nothing stalls: nan
    assert all(t.isnan().all() for t in M.stalled_at_riser(at, moving, x, term, x_from=1.0, x_to=3.0))


def test_goal_time_agrees_with_success() -> None:
    """Property: reached_goal within k steps <=> goal_time <= k * dt, on random records."""
    g = torch.Generator().manual_seed(0)
    for _ in range(20):
        x = torch.rand(50, 16, generator=g).cumsum(0) * 0.1        # [T, N], increasing
        term = torch.rand(50, 16, generator=g) < 0.02
        k = int(torch.randint(1, 50, (1,), generator=g))
        ok = M.reached_goal(x, term, goal_x=1.5, within_steps=k)
        assert torch.equal(ok, M.goal_time(x, term, goal_x=1.5, dt=0.02) <= k * 0.02 + 1e-9)


def test_robot_held_still_fails_and_teleported_robot_succeeds() -> None:
    sc = S.linear_stairs(0.10, seconds=2.0)
    env = scenario_env(CFG, sc, num_robots=2, seed=0)
    base = env.base_env
    steps = {"t": 0}

    def teleport(td: TensorDictBase) -> TensorDictBase:
        steps["t"] += 1
        if steps["t"] == 20:                             # robot 1 jumps onto the top of the flight, standing
            qpos = base.sim.qpos().clone()
            qpos[1, 0] += sc.goal_x + 0.1
            qpos[1, 2] = base.terrain_height(qpos[1:2, :2])[0] + base.cfg.robot.spawn_height
            base.teleport(torch.tensor([1]), qpos[1:2])
        return zero_policy(td)

    out = run_scenario(CFG, teleport, sc, num_robots=2, env=env)["per_robot"]
    assert out["success"].tolist() == [False, True]
    assert not out["fell"].any()


def test_calf_collisions_counted_on_a_planted_contact() -> None:
    sc = S.flat()
    sc = dataclasses.replace(sc, seconds=1.0)
    env = scenario_env(CFG, sc, num_robots=2, seed=0)
    base = env.base_env
    steps = {"t": 0}

    def kneel(td: TensorDictBase) -> TensorDictBase:
        steps["t"] += 1
        if steps["t"] == 10:                             # robot 0 is put down on its knees: 4 calves touch
            qpos = base.sim.qpos().clone()
            qpos[0, 2] = base.terrain_height(qpos[0:1, :2])[0] + 0.06
            qpos[0, base.physics.jq] = torch.tensor([0.0, 1.2, -2.7] * 4)
            base.teleport(torch.tensor([0]), qpos[0:1])
        return zero_policy(td)

    out = run_scenario(CFG, kneel, sc, num_robots=2, env=env)["per_robot"]
    assert out["calf_collisions"][0] >= 4 and out["calf_collisions"][1] == 0


def _records(T: int, N: int, **given: torch.Tensor) -> dict[str, torch.Tensor]:
    """A run's [T, N, ...] records as run_scenario stacks them: standing robots, nothing estimated, except ``given``."""
    return {"x": torch.zeros(T, N), "term": torch.zeros(T, N, dtype=torch.bool), "cmd": torch.zeros(T, N, 2),
            "v": torch.zeros(T, N, 3), "v_hat": torch.zeros(T, N, 3), "calf": torch.zeros(T, N),
            "dist": torch.zeros(T, N), "h": torch.zeros(T, N, 187), "h_hat": torch.zeros(T, N, 187),
            "overflow": torch.zeros(T, N)} | given


def test_summary_has_every_figure() -> None:
    T, N = 5, 3
    rec = _records(T, N, v_hat=torch.ones(T, N, 3), h_hat=torch.full((T, N, 187), 0.5),
                   overflow=torch.tensor([0.0, 2.0, 0.0]).expand(T, N))
    s = summarize(S.flat(), rec, 0.02)["summary"]
    assert s["success_rate"] == 1.0 and s["est_err_xyz"] == [1.0, 1.0, 1.0] and abs(s["recon_err_mean"] - 0.5) < 1e-6
    assert abs(s["box_overflow_rate"] - 1 / 3) < 1e-6


def test_the_summary_names_the_feet_of_its_per_foot_figures() -> None:
    """A stairs row carries the run's foot names beside its per-foot riser shares, in the records' foot order."""
    T, N = 4, 2
    rec = _records(T, N, x=torch.full((T, N), 2.0), at_riser=torch.tensor([False, False, True, False]).expand(T, N, 4))
    names = ("front_left", "front_right", "hind_left", "hind_right")
    s = summarize(S.linear_stairs(0.15), rec, 0.02, feet=names)["summary"]
    assert s["feet"] == list(names) and s["stalled_at_riser_feet"] == [0.0, 0.0, 1.0, 0.0]


def test_scenarios_run_under_nominal_or_randomized_physics_as_asked() -> None:
    from dwqpp.envs.randomization import nominal_physics

    sc = S.flat()
    nominal = scenario_env(CFG, sc, num_robots=4, seed=0, physics="nominal").base_env
    nominal.reset()
    assert not nominal.cfg.randomization.enabled
    assert torch.equal(nominal.task.physics_params.cpu(), nominal_physics(4))
    randomized = scenario_env(CFG, sc, num_robots=4, seed=0, physics="randomized").base_env
    randomized.reset()
    assert randomized.cfg.randomization.enabled and randomized.cfg.randomization.push_vel == 0.0    # no pushes
    assert not torch.equal(randomized.task.physics_params.cpu(), nominal_physics(4))
    lo, hi = CFG.env.randomization.friction
    assert ((lo <= randomized.task.physics_params[:, -1]) & (randomized.task.physics_params[:, -1] <= hi)).all()
    with pytest.raises(ValueError, match="physics must be one of"):
        scenario_env(CFG, sc, num_robots=4, seed=0, physics="ideal")


def test_scenario_env_starts_face_x_at_the_default_pose_and_spread_only_when_asked() -> None:
    from dwqpp.envs.rotations import yaw_of
    from dwqpp.evaluation.protocol import SETS

    sc = S.linear_stairs(0.10)
    exact = scenario_env(CFG, sc, num_robots=16, seed=0, physics="nominal").base_env
    spread = scenario_env(CFG, sc, num_robots=16, seed=0, physics="nominal", start_yaw=0.15,
                          start_joint_noise=0.02).base_env
    exact.reset()
    spread.reset()
    q0 = exact.physics.q0
    assert yaw_of(exact.sim.qpos()[:, 3:7]).abs().max() < 1e-6
    assert torch.equal(exact.sim.qpos()[:, exact.physics.jq], q0.expand(16, -1))
    yaw = yaw_of(spread.sim.qpos()[:, 3:7])
    assert yaw.abs().max() <= 0.15 + 1e-6 and yaw.std() > 0.03
    assert 0.01 < (spread.sim.qpos()[:, spread.physics.jq] - q0).std() < 0.03
    assert [s.name for s in SETS["stairs_10_20"]()] == [f"stairs_rise{r:.2f}_run0.3" for r in (0.10, 0.15, 0.20)]


def test_the_protocol_spreads_its_starts_and_records_them() -> None:
    """run_scenario starts the robots spread by default (headings differ under nominal physics), from line starts when
    asked; starts_of reads a results file's spread back (files written before the spread: line starts). That
    evaluate() writes it: tests/test_seeds.py, on a whole run."""
    from dwqpp.envs.rotations import yaw_of
    from dwqpp.evaluation.scenarios import LINE_STARTS, describe_starts, protocol_starts, starts_of

    assert protocol_starts() == {"yaw": 0.15, "joint_noise": 0.02}                 # the sim-to-sim bridge's spread
    with pytest.raises(ValueError, match="start yaw must be in"):
        protocol_starts(-0.1, 0.0)
    with pytest.raises(ValueError, match="start joint noise in"):
        protocol_starts(0.1, 0.6)
    sc = dataclasses.replace(S.flat(), seconds=0.1)
    yaws = {}
    for name, starts in (("spread", None), ("line", LINE_STARTS)):
        def first_step(base, td, t, name=name) -> None:
            if t == 0:
                yaws[name] = yaw_of(base.sim.qpos()[:, 3:7])
        run_scenario(CFG, zero_policy, sc, num_robots=8, physics="nominal", starts=starts, on_step=first_step)
    assert yaws["spread"].std() > 0.03 and yaws["line"].abs().max() < 1e-6
    assert describe_starts(protocol_starts()).endswith("headings ~ U(-0.15, 0.15) rad, joints at the default pose + "
                                                       "N(0, 0.02^2) rad.")
    assert "near-copies" in describe_starts(LINE_STARTS)
    assert starts_of({"physics": {"nominal": {"robots": 2}}}) == LINE_STARTS                 # written before the spread
    assert starts_of({"physics": {"nominal": {"starts": protocol_starts()}}}) == protocol_starts()
    assert starts_of({"robots": 2, "starts": LINE_STARTS, "physics": "nominal"}) == LINE_STARTS


def test_the_recipes_start_flags_default_to_the_protocol_and_refuse_a_spread_out_of_bounds() -> None:
    """add_start_flags / parsed_starts / start_flags: what recipes/evaluate.py, seeds.py and deploy_sim.py share."""
    import argparse

    from dwqpp.evaluation.scenarios import add_start_flags, parsed_starts, protocol_starts, start_flags

    p = argparse.ArgumentParser()
    add_start_flags(p)
    assert parsed_starts(p.parse_args([])) == protocol_starts()
    line = parsed_starts(p.parse_args(["--start-yaw", "0", "--start-joint-noise", "0"]))
    assert line == {"yaw": 0.0, "joint_noise": 0.0} and start_flags(line) == "--start-yaw 0 --start-joint-noise 0"
    assert parsed_starts(p.parse_args(start_flags(protocol_starts()).split())) == protocol_starts()   # round trip
    with pytest.raises(SystemExit, match="--start-yaw / --start-joint-noise: start yaw must be in"):
        parsed_starts(p.parse_args(["--start-yaw", "4"]))


def test_the_report_shows_the_riser_share_and_reads_older_results() -> None:
    """report.markdown's riser column: the share and its top foot (by the run's foot names, the Go1's for results
    without them); '–' for results written before it, for no stall (nan) and for scenarios without a goal; no bracket
    when no foot was at a riser."""
    from dwqpp.evaluation.report import markdown

    row = {"success_rate": 0.5, "fall_rate": 0.0, "distance_mean_std": [2.0, 0.1],
           "calf_collisions_mean_std": [1.0, 0.5], "track_err_mean": 0.2, "est_err_xyz": [0.1, 0.1, 0.1],
           "recon_err_mean": 0.03, "box_overflow_rate": 0.0,
           "goal_time_median": 8.0, "stall_share_mean": 0.4}
    cases = {"a": row | {"stalled_at_riser_mean": 0.9, "stalled_at_riser_feet": [0.0, 0.2, 0.85, 0.0]},
             "b": row, "c": row | {"stalled_at_riser_mean": float("nan"), "stalled_at_riser_feet": [float("nan")] * 4},
             "d": row | {"stalled_at_riser_mean": 0.0, "stalled_at_riser_feet": [0.0] * 4},
             "e": row | {"stalled_at_riser_mean": 0.5, "stalled_at_riser_feet": [0.5, 0.0, 0.0, 0.0],
                         "feet": ["front_left_foot", "front_right_foot", "hind_left_foot", "hind_right_foot"]}}
    results = {"robots": 4, "seed": 0, "sets": {"s": ["stairs"]},
               "checkpoints": {n: {"stairs": r} for n, r in cases.items()}}
    md = markdown(results, "cmd")
    assert "| a | stairs | 0.200 | 0.100 | 0.100 | 0.100 | 0.030 | 0.0 | 8.00 | 40.0 | 90.0 (RL 85) |" in md
    assert "| b | stairs |" in md and md.split("| b | stairs |")[1].split("\n")[0].endswith("| 40.0 | – |")
    assert md.split("| c | stairs |")[1].split("\n")[0].endswith("| 40.0 | – |")
    assert md.split("| d | stairs |")[1].split("\n")[0].endswith("| 40.0 | 0.0 |")
    assert md.split("| e | stairs |")[1].split("\n")[0].endswith("| 40.0 | 50.0 (front_left 50) |")   # the run's names
