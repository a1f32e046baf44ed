"""Watch trained policies: robots on a chosen terrain with fixed commands, as a video and a rerun recording.

    python recipes/play.py checkpoints/dreamwaqpp --terrain linear_stairs --step-rise 0.10 --video stairs.mp4
    python recipes/play.py checkpoints/dreamwaqpp checkpoints/dreamwaq_blind --names "DreamWaQ++" "DreamWaQ (blind)" \\
        --terrain linear_stairs --step-rise 0.10 --seconds 8 --video stairs.gif       # side by side
    python recipes/play.py CKPT --terrain stairs_up --difficulty 0.3 --out play.rrd --spawn

The robots start on a line across the tile's centre facing +x in the default pose (the evaluation's line, without
its spread of headings and joints: ``recipes/evaluate.py``), with the forward command ``--vx`` and yaw-rate commands
that hold that heading; ``--terrain linear_stairs`` is the
evaluation's flight (10 steps of ``--step-rise`` and 0.3 m treads from 1 m ahead).

``--video`` (.mp4 or .gif) renders the MuJoCo scene headless (``MUJOCO_GL=egl`` is chosen when there is no
display): for every checkpoint its first ``--video-robots`` robots side by side, a camera following each, with the
command, the true and the estimated forward velocity and the time written on the frame. ``--out`` writes a rerun
recording (the default when there is no ``--video``): the terrain mesh, the robots' geoms as meshes moving with their
bodies, the exteroceptive memory coloured by age, the reconstructed height map h_tilde against the true one, and
commanded against estimated velocity, in a blueprint that opens on the 3-D view beside the velocity plots. Every
checkpoint gets the same terrain, seed and commands.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from dwqpp.evaluation.video import FORMATS, CameraCfg, RobotCamera, caption, headless_gl, tile, write_video

headless_gl()                                     # before mujoco is imported

import torch  # noqa: E402
from tqdm import trange  # noqa: E402

from dwqpp.envs.terrain import TerrainCfg, tile_params  # noqa: E402
from dwqpp.envs.terrain_tiles import KINDS  # noqa: E402
from dwqpp.evaluation import scenarios as S  # noqa: E402
from dwqpp.evaluation.play_log import RerunLog  # noqa: E402
from dwqpp.evaluation.runner import hold_heading, scenario_env  # noqa: E402
from dwqpp.training.build import make_agent, quadruped  # noqa: E402
from dwqpp.training.checkpoint import WEIGHTS, WEIGHTS_HELP, CheckpointError, load_policy_state  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", type=Path, nargs="+", help="checkpoint files or run folders")
    p.add_argument("--names", nargs="*", default=None, help="one label per checkpoint (default: folder names)")
    p.add_argument("--terrain", choices=KINDS, default="stairs_up")
    p.add_argument("--difficulty", type=float, default=0.3, help="terrain difficulty in [0, 1]")
    p.add_argument("--step-rise", type=float, default=0.10, help="linear_stairs rise [m]")
    p.add_argument("--num-robots", type=int, default=4)
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--vx", type=float, default=0.6, help="forward command [m/s]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--physics", choices=("randomized", "nominal"), default="randomized",
                   help="randomized: the training's physics ranges (no pushes); nominal: the model's values")
    p.add_argument("--out", type=Path, default=None, help="rerun recording (.rrd; default play.rrd without --video)")
    p.add_argument("--spawn", action="store_true", help="open the rerun viewer as well")
    p.add_argument("--video", type=Path, default=None, help="video file, .mp4 or .gif")
    p.add_argument("--video-robots", type=int, default=1, help="robots per checkpoint in the video")
    p.add_argument("--fps", type=float, default=25.0, help="video frame rate (at most the 50 Hz control rate)")
    p.add_argument("--size", type=int, nargs=2, default=(480, 360), metavar=("W", "H"), help="frame size per robot")
    p.add_argument("--weights", choices=WEIGHTS, default="auto", help=WEIGHTS_HELP)
    a = p.parse_args()
    names = a.names or [c.name if c.is_dir() else (c.parent.name or c.stem) for c in a.checkpoints]
    checks = [(0.0 <= a.difficulty <= 1.0, f"--difficulty must be in [0, 1], got {a.difficulty}"),
              (1 <= a.num_robots <= 256, f"--num-robots must be in [1, 256], got {a.num_robots}"),
              (len(names) == len(a.checkpoints), f"--names needs one name per checkpoint, got {len(names)}"),
              (a.video is None or a.video.suffix in FORMATS, f"--video must end in one of {FORMATS}, got {a.video}"),
              (1 <= a.video_robots <= a.num_robots, f"--video-robots must be in [1, --num-robots], got "
                                                     f"{a.video_robots}"),
              (1.0 <= a.fps <= 50.0, f"--fps must be in [1, 50], got {a.fps}"),
              (0.1 <= a.seconds <= 120.0, f"--seconds must be in [0.1, 120], got {a.seconds}"),
              (16 <= a.size[0] <= 3840 and 16 <= a.size[1] <= 2160, f"--size must be within 16-3840 x 16-2160 px, "
                                                                     f"got {a.size[0]} x {a.size[1]}")]
    for ok, msg in checks:
        if not ok:
            raise SystemExit(msg)
    try:
        loaded = [load_policy_state(c, a.weights) for c in a.checkpoints]
    except (CheckpointError, ValueError, FileNotFoundError) as e:
        raise SystemExit(str(e)) from None
    out = a.out if a.out is not None else (Path("play.rrd") if a.video is None else None)
    sc = (S.linear_stairs(a.step_rise, vx=a.vx, seconds=a.seconds) if a.terrain == "linear_stairs" else
          S.Scenario(name=a.terrain, tile=tile_params(TerrainCfg(), a.terrain, a.difficulty), vx=a.vx,
                     seconds=a.seconds))
    runs = []
    for (state, cfg), name in zip(loaded, names, strict=True):
        env = scenario_env(cfg, sc, a.num_robots, a.seed, a.physics)
        agent = make_agent(cfg, seed=cfg.seed)
        agent.loss.load_state_dict(state)
        agent.noise.deterministic = True
        runs.append({"name": name, "env": env, "agent": agent, "td": env.reset()})
    terrain = quadruped(runs[0]["env"]).terrain
    cams = ([RobotCamera(quadruped(r["env"]), CameraCfg(width=a.size[0], height=a.size[1])) for r in runs]
            if a.video is not None else [])
    log = RerunLog(quadruped(runs[0]["env"]), terrain, out, spawn=a.spawn) if out is not None else None
    dt = quadruped(runs[0]["env"]).dt
    every = max(1, round(1.0 / (a.fps * dt)))
    steps, frames, render_s = round(a.seconds / dt), [], 0.0
    for t in trange(steps, desc="play"):
        for r in runs:
            hold_heading(quadruped(r["env"]))
            with torch.no_grad():
                r["td"] = r["agent"].rollout_policy(r["td"])
                r["td"]["action"] = r["td"]["loc"]                       # deterministic: the action mean
        if log is not None:
            log.step(t, runs[0]["td"])
        if cams and t % every == 0:
            t0 = time.perf_counter()
            frames.append(tile([cam.render(i, caption(r["name"], r["td"], i, t * dt, quadruped(r["env"])))
                                for r, cam in zip(runs, cams, strict=True) for i in range(a.video_robots)]))
            render_s += time.perf_counter() - t0
        for r in runs:
            r["td"] = r["env"].step(r["td"])["next"]
    if log is not None:
        print(f"wrote {out} ({steps} steps, {a.num_robots} robots of {runs[0]['name']})")
    if a.video is not None:
        write_video(a.video, frames, fps=1.0 / (every * dt))
        per = render_s / max(len(frames) * len(runs) * a.video_robots, 1)
        print(f"wrote {a.video} ({len(frames)} frames of {frames[0].shape[1]} x {frames[0].shape[0]} px, "
              f"{per * 1000:.0f} ms per rendered robot frame)")


if __name__ == "__main__":
    main()
