"""Sim-to-sim: the deployment runtime drives a MuJoCo model of its own over a course, without ``dwqpp.envs``.

    python recipes/deploy_sim.py checkpoints/dreamwaqpp checkpoints/dreamwaq_blind --out-dir runs/deploy_sim
    python recipes/deploy_sim.py CKPT --model my_go1.xml --joint-map map.json --models nominal --courses stairs

Each checkpoint is exported (``recipes/export.py``'s files, under ``--out-dir``) and run through
``dwqpp.deploy.Runtime`` (ONNX, numpy history and memory) and ``dwqpp.deploy.bridge`` (the robot MJCF given by
``--model`` with torque motors, a 200 Hz PD loop of the contract's gains, its own ray casts at the contract's sensor
pose). ``--models``: ``nominal`` (the MJCF with the contract's simulator settings: 5 ms timestep, Newton with the
training's iterations), ``perturbed`` (trunk mass +20 %, armature x2, friction 0.6, CG solver, 2.5 ms timestep) or
both. ``--runs`` robots per course start at lateral offsets over +-0.4 m, headings ~ U(-s, s) (``--start-yaw``, 0.15
rad) and joints at the default pose + N(0, s^2) (``--start-joint-noise``, 0.02 rad), the evaluation's flags. The
courses: ``flat`` (20 s, success = no fall), ``stairs`` (10 steps of ``--rise`` and 0.3 m treads, success = the last
step within 10 s, as the evaluation's flight) and ``slope`` (12 degrees over 3 m, success = 4.5 m within 12 s).
Writes ``results.json`` (with the spread as ``starts``), ``report.md`` and a rerun recording of the first run of each
course (``deploy_sim.rrd``: the course boxes, the robot's meshes moving with its bodies, the base trajectory,
commanded and true forward velocity).

Beside each nominal stair flight it runs the project env's evaluation of the same flight (``dwqpp.evaluation``,
nominal physics, as many robots, the same start spread), so the sim-to-sim gap is read from one run
(``--no-env-reference`` skips it). The spread (the evaluation protocol's own, ``START_YAW`` and
``START_JOINT_NOISE`` of ``dwqpp.evaluation.scenarios``) matters: from one start (facing +x, the default pose) every
bridge run is the same trajectory, while a slow climber's success within 10 s depends on where its gait meets the
first riser (docs/deployment.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from dwqpp.deploy import Runtime
from dwqpp.deploy.bridge import COURSES, Bridge, build_model, course
from dwqpp.evaluation.play_log import log_robot_meshes, log_robot_poses
from dwqpp.evaluation.scenarios import add_start_flags, parsed_starts
from dwqpp.evaluation.scene_view import BodyPoses
from dwqpp.training.checkpoint import CheckpointError, read_policy
from dwqpp.training.export import export

DEFAULT_MODEL = Path(__file__).resolve().parents[1] / "dwqpp" / "envs" / "assets" / "go1.xml"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoints", type=Path, nargs="+")
    p.add_argument("--names", nargs="*", default=None)
    p.add_argument("--model", type=Path, default=DEFAULT_MODEL, help="robot MJCF (root body 'trunk')")
    p.add_argument("--joint-map", type=Path, default=None, help="JSON {contract joint name: model joint name}")
    p.add_argument("--models", choices=("nominal", "perturbed", "both"), default="both")
    p.add_argument("--courses", nargs="+", choices=COURSES, default=list(COURSES))
    p.add_argument("--rise", type=float, default=0.10, help="stair rise [m]")
    p.add_argument("--runs", type=int, default=16)
    p.add_argument("--vx", type=float, default=None, help="forward command [m/s] (default: flat and slope 0.5, "
                   "stairs 0.6 as the evaluation's flight)")
    add_start_flags(p)                            # the evaluation's flags and spread
    p.add_argument("--joint-noise", dest="start_joint_noise", type=float, default=argparse.SUPPRESS,
                   help=argparse.SUPPRESS)          # the earlier name of --start-joint-noise
    p.add_argument("--no-env-reference", action="store_true",
                   help="skip the project env's run of the nominal stair flight with the same starts")
    p.add_argument("--out-dir", type=Path, default=Path("runs/deploy_sim"))
    a = p.parse_args()
    names = a.names or [c.name if c.is_dir() else (c.parent.name or c.stem) for c in a.checkpoints]
    if len(names) != len(a.checkpoints):
        raise SystemExit(f"--names needs one name per checkpoint ({len(a.checkpoints)}), got {len(names)}")
    if not a.model.is_file():
        raise SystemExit(f"--model {a.model} is not a file")
    if not 1 <= a.runs <= 256 or not (a.vx is None or 0.0 < a.vx <= 1.5) or not 0.0 < a.rise <= 0.3:
        raise SystemExit("--runs must be in [1, 256], --vx in (0, 1.5] m/s, --rise in (0, 0.3] m")
    starts = parsed_starts(a)                     # the evaluation protocol's bounds on a spread
    joint_map = json.loads(a.joint_map.read_text()) if a.joint_map else None
    try:
        loaded = [read_policy(c) for c in a.checkpoints]
    except (CheckpointError, ValueError) as e:
        raise SystemExit(str(e)) from None
    import rerun as rr

    a.out_dir.mkdir(parents=True, exist_ok=True)
    rr.init("dwqpp_deploy_sim")
    rr.save(str(a.out_dir / "deploy_sim.rrd"))
    models = ["nominal", "perturbed"] if a.models == "both" else [a.models]
    results: dict = {"model": str(a.model), "runs": a.runs, "vx": a.vx, "rise": a.rise, "starts": starts,
                     "results": {}}
    for name, (state, cfg, _) in zip(names, loaded, strict=True):
        rt = Runtime(export(cfg, state, a.out_dir / f"export_{name}")["onnx"].parent)
        for variant in models:
            for cname in a.courses:
                c = course(cname, rise=a.rise)
                model = build_model(str(a.model), c, perturb=variant == "perturbed", simulator=rt.contract["simulator"])
                bridge = Bridge(model, rt, joint_map)
                runs = []
                yaws = np.random.default_rng(0).uniform(-a.start_yaw, a.start_yaw, a.runs)
                for i in range(a.runs):
                    y0 = 0.8 * (i / max(a.runs - 1, 1) - 0.5)                 # spread over +-0.4 m
                    runs.append(bridge.run(c, vx=a.vx, y0=y0, yaw0=float(yaws[i]),
                                           joint_noise=a.start_joint_noise, seed=i))
                    if i == 0:
                        _log_run(rr, f"{name}/{variant}/{cname}", bridge, c.vx if a.vx is None else a.vx)
                row = {"success_rate": float(np.mean([r["success"] for r in runs])),
                       "fall_rate": float(np.mean([r["fell"] for r in runs])),
                       "track_err_x": float(np.mean([r["track_err_x"] for r in runs])),
                       "final_x_mean": float(np.mean([r["final_x"] for r in runs])), "per_run": runs}
                if cname == "stairs" and variant == "nominal" and not a.no_env_reference:
                    row["env"] = env_reference(state, cfg, a.rise, a.vx, a.runs, a.start_yaw, a.start_joint_noise)
                results["results"].setdefault(name, {}).setdefault(variant, {})[cname] = row
                env = (f"; the env with the same starts: success {100 * row['env']['success_rate']:5.1f} %"
                       if "env" in row else "")
                print(f"{name:>16} {variant:>9} {cname:>6}: success {100 * row['success_rate']:5.1f} %, falls "
                      f"{100 * row['fall_rate']:5.1f} %, |v_x - command| {row['track_err_x']:.3f} m/s{env}")
    (a.out_dir / "results.json").write_text(json.dumps(results, indent=1))
    lines = [f"# Sim-to-sim ({a.model.name}, {a.runs} runs per course)", "",
             "    python recipes/deploy_sim.py " + " ".join(sys.argv[1:]), "",
             f"Starts: lateral offsets over +-0.4 m, headings ~ U(-{a.start_yaw:g}, {a.start_yaw:g}) rad, joints at "
             f"the default pose + N(0, {a.start_joint_noise:g}^2) rad. Env: the project env's evaluation of the same "
             "flight (nominal physics, as many robots, the same start spread).", "",
             "| policy | model | course | success [%] | falls [%] | mean abs(v_x - command) [m/s] | final x [m] "
             "| env success [%] | env distance [m] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, by_model in results["results"].items():
        for variant, by_course in by_model.items():
            for cname, row in by_course.items():
                e = row.get("env")
                env = f"{100 * e['success_rate']:.1f} | {e['distance_mean']:.2f}" if e else " | "
                lines.append(f"| {name} | {variant} | {cname} | {100 * row['success_rate']:.1f} | "
                             f"{100 * row['fall_rate']:.1f} | {row['track_err_x']:.3f} | {row['final_x_mean']:.2f} "
                             f"| {env} |")
    (a.out_dir / "report.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out_dir / 'results.json'}, {a.out_dir / 'report.md'} and {a.out_dir / 'deploy_sim.rrd'}")


def env_reference(state: dict, cfg, rise: float, vx: float | None, robots: int, start_yaw: float,
                  joint_noise: float) -> dict:
    """The project env's evaluation of the bridge's stair flight (nominal physics) from the same start spread:
    success rate, fall rate and mean distance of ``robots`` robots."""
    from dwqpp.evaluation.runner import checkpoint_policy, run_scenario, scenario_env
    from dwqpp.evaluation.scenarios import linear_stairs

    sc = linear_stairs(rise) if vx is None else linear_stairs(rise, vx=vx)
    env = scenario_env(cfg, sc, robots, 0, "nominal", start_yaw=start_yaw, start_joint_noise=joint_noise)
    out = run_scenario(cfg, checkpoint_policy(cfg, state), sc, num_robots=robots, env=env, physics="nominal")
    env.close()
    s = out["summary"]
    return {"success_rate": s["success_rate"], "fall_rate": s["fall_rate"],
            "distance_mean": float(out["per_robot"]["distance"].mean())}


def _log_run(rr, path: str, bridge: Bridge, vx: float) -> None:
    """The course's boxes, the robot's geoms as meshes moving with its bodies, the base trajectory and the forward
    velocity (command ``vx``) of the run just finished (replayed from the bridge's log of it)."""
    m = bridge.model
    names = log_robot_meshes([f"{path}/robot"], m, bridge.trunk)
    poses = BodyPoses(m)
    boxes = [g for g in range(m.ngeom) if m.geom_type[g] == 6 and m.geom_bodyid[g] == 0]     # mjGEOM_BOX
    if boxes:
        quats = [rr.Quaternion(xyzw=[q[1], q[2], q[3], q[0]]) for q in m.geom_quat[boxes]]
        rr.log(f"{path}/course", rr.Boxes3D(centers=m.geom_pos[boxes], half_sizes=m.geom_size[boxes],
                                            quaternions=quats), static=True)
    if bridge.qpos_log:
        rr.log(f"{path}/base", rr.LineStrips3D([np.array(bridge.qpos_log)[:, :3]]), static=True)
        for k, (qpos, v) in enumerate(zip(bridge.qpos_log, bridge.vx_log, strict=True)):
            rr.set_time("step", sequence=k)
            log_robot_poses(f"{path}/robot", names, *poses(qpos))
            rr.log(f"{path}/vx/true", rr.Scalars(v))
            rr.log(f"{path}/vx/command", rr.Scalars(vx))


if __name__ == "__main__":
    main()
