"""The sim-to-sim bridge: its own model (torque motors, course, perturbations), and the released exports walking it."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from dwqpp.deploy import Runtime
from dwqpp.deploy.bridge import Bridge, build_model, course

ROOT = Path(__file__).resolve().parents[2]

GO1 = str(ROOT / "dwqpp" / "envs" / "assets" / "go1.xml")


def test_model_has_torque_motors_a_course_and_the_perturbations() -> None:
    c = course("stairs")
    nominal, perturbed = build_model(GO1, c), build_model(GO1, c, perturb=True)
    assert (nominal.actuator_biastype == mujoco.mjtBias.mjBIAS_NONE).all()          # motors: ctrl is the torque
    assert (nominal.actuator_gainprm[:, 0] == 1.0).all()
    boxes = (nominal.geom_type == mujoco.mjtGeom.mjGEOM_BOX) & (nominal.geom_bodyid == 0)
    assert boxes.sum() == 10 and np.isclose((nominal.geom_pos[boxes, 2] + nominal.geom_size[boxes, 2]).max(), 1.0)
    trunk = mujoco.mj_name2id(nominal, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    assert np.isclose(perturbed.body_mass[trunk], 1.2 * nominal.body_mass[trunk])
    assert np.allclose(perturbed.dof_armature[6:], 2 * nominal.dof_armature[6:])
    assert (perturbed.geom_friction[:, 0] == 0.6).all() and perturbed.opt.timestep == 0.0025
    with pytest.raises(ValueError, match="course must be one of"):
        course("ice")


@pytest.mark.parametrize("name", ["dreamwaqpp", "dreamwaq_blind"])
def test_released_exports_walk_the_bridge(exports, name: str) -> None:
    export_dir, _ = exports[name]
    c = course("flat", seconds=4.0)
    for perturb in (False, True):
        r = Bridge(build_model(GO1, c, perturb=perturb), Runtime(export_dir)).run(c, vx=0.5)
        assert r["success"] and not r["fell"] and r["track_err_x"] < 0.2, (perturb, r)


def test_runs_repeat_from_the_same_start_and_joint_noise_spreads_them(exports) -> None:
    export_dir, _ = exports["dreamwaq_blind"]
    c = course("flat", seconds=1.0)
    b = Bridge(build_model(GO1, c), Runtime(export_dir))
    final = [b.run(c, joint_noise=noise, seed=seed)["final_x"] for noise, seed in ((0.0, 0), (0.0, 1), (0.02, 1))]
    assert final[0] == final[1] != final[2]         # no noise: the seed draws nothing; 0.02 rad: another trajectory


def test_a_joint_map_that_does_not_fit_is_refused(exports) -> None:
    export_dir, _ = exports["dreamwaq_blind"]
    with pytest.raises(ValueError, match="no joint 'nope'"):
        Bridge(build_model(GO1, course("flat")), Runtime(export_dir), {"FL_hip_joint": "nope"})


def test_deploy_sim_recipe_writes_results_report_and_recording(tmp_path) -> None:
    env = dict(os.environ, RERUN_ANALYTICS="0")
    done = subprocess.run([sys.executable, "recipes/deploy_sim.py", "checkpoints/dreamwaq_blind", "--runs", "1",
                           "--models", "nominal", "--courses", "stairs", "--out-dir", str(tmp_path),
                           "--joint-noise", "0.01"], cwd=ROOT, env=env,     # the earlier name of --start-joint-noise
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    written = json.loads((tmp_path / "results.json").read_text())
    assert written["starts"] == {"yaw": 0.15, "joint_noise": 0.01}                   # the spread it ran
    res = written["results"]["dreamwaq_blind"]["nominal"]["stairs"]
    assert set(res) >= {"success_rate", "fall_rate", "track_err_x", "final_x_mean"} and len(res["per_run"]) == 1
    assert set(res["env"]) == {"success_rate", "fall_rate", "distance_mean"}         # the env's run of the flight
    row = next(line for line in (tmp_path / "report.md").read_text().splitlines() if "| stairs |" in line)
    assert row.count("|") == 10 and f"| {100 * res['env']['success_rate']:.1f} |" in row
    assert "| dreamwaq_blind | nominal | stairs |" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "deploy_sim.rrd").stat().st_size > 1000
