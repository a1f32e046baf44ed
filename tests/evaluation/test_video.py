"""Videos and recordings: 10 frames rendered headless to MP4 and GIF (decoded back), the rerun recording of the
released policy on a stair flight holds the robot meshes and the terrain mesh (read back with ``rerun rrd print``)."""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from dwqpp.envs.terrain import single_tile_terrain
from dwqpp.envs.terrain_tiles import TileParams
from dwqpp.evaluation.scene_view import render_model, robot_meshes
from dwqpp.evaluation.video import CameraCfg, RobotCamera, overlay, tile, write_video
from dwqpp.training.build import make_env, quadruped
from dwqpp.training.presets import smoke_preset

ROOT = Path(__file__).resolve().parents[2]
STAIRS = TileParams(kind="linear_stairs", step_rise=0.1, step_run=0.3, num_steps=8)


def stairs_env(n: int = 2):
    cfg = smoke_preset()
    cfg = dataclasses.replace(cfg, env=dataclasses.replace(cfg.env, num_envs=n, nthread=1))
    return make_env(cfg, seed=0, terrain=single_tile_terrain(STAIRS, rng=np.random.default_rng(0)))


def test_ten_frames_to_mp4_and_gif(tmp_path: Path) -> None:
    import imageio.v2 as imageio
    import imageio.v3 as iio

    env = stairs_env()
    td = env.reset()
    cam = RobotCamera(quadruped(env), CameraCfg(width=160, height=120))
    frames = []
    for k in range(10):
        td["action"] = torch.zeros(2, 12)
        td = env.step(td)["next"]
        frames.append(tile([cam.render(0, [f"t = {k}"]), cam.render(1)]))
    cam.close()
    assert frames[0].shape == (120, 320, 3) and frames[0].dtype == np.uint8
    assert frames[0][60:, :].std() > 5                                    # a scene, not a blank frame
    mp4, gif = write_video(tmp_path / "a.mp4", frames, 25), write_video(tmp_path / "a.gif", frames, 25)
    reader = imageio.get_reader(mp4, format="FFMPEG")
    assert reader.count_frames() == 10 and tuple(reader.get_meta_data()["size"]) == (320, 120)
    assert iio.imread(gif).shape == (10, 120, 320, 3)
    with pytest.raises(ValueError, match="must end in one of"):
        write_video(tmp_path / "a.avi", frames, 25)


def test_overlay_and_tile_shapes() -> None:
    f = np.zeros((40, 60, 3), np.uint8)
    assert overlay(f, ["hello"]).shape == f.shape and overlay(f, ["hello"])[5:15].max() > 0
    with pytest.raises(ValueError, match="one shape"):
        tile([f, np.zeros((40, 61, 3), np.uint8)])


def test_robot_meshes_cover_every_robot_body() -> None:
    base = quadruped(stairs_env(1))
    model = render_model(base)
    meshes = robot_meshes(model, base.index.trunk_body)
    assert len(meshes) == model.nbody - base.index.trunk_body                  # trunk, 4 x (hip, thigh, calf)
    assert all(len(m.faces) > 0 for m in meshes.values())


@pytest.mark.skipif(shutil.which("rerun") is None and not (Path(sys.executable).parent / "rerun").exists(),
                    reason="the rerun CLI is not installed")
def test_released_policy_recording_holds_robot_and_terrain_meshes(tmp_path: Path) -> None:
    rrd = tmp_path / "stairs.rrd"
    env = dict(os.environ, MUJOCO_GL="egl", RERUN_ANALYTICS="0")
    res = subprocess.run([sys.executable, "recipes/play.py", "checkpoints/dreamwaqpp", "--terrain", "linear_stairs",
                          "--seconds", "0.2", "--num-robots", "1", "--out", str(rrd)], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    cli = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    out = subprocess.run([cli, "rrd", "print", str(rrd)], env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    meshes = set(re.findall(r" - (/\S+) - data columns: \[[^]]*Mesh3D:vertex_positions", out.stdout))
    assert "/world/terrain" in meshes
    assert {f"/world/robots/0/{b}" for b in ("trunk", "FL_calf", "RR_thigh")} <= meshes, sorted(meshes)
    moving = set(re.findall(r" - (/\S+) - data columns: \[[^]]*Transform3D:translation", out.stdout))
    assert "/world/robots/0/trunk" in moving
