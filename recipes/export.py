"""Export a trained policy's deployed path (encoders + actor) to TorchScript and ONNX, with a contract JSON.

    python recipes/export.py runs/dreamwaqpp/checkpoint.pt --out-dir export/
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dwqpp.evaluation.recorded import recorded_inputs
from dwqpp.training.checkpoint import WEIGHTS, WEIGHTS_HELP, read_policy
from dwqpp.training.export import check_onnx, export


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", type=Path)
    p.add_argument("--out-dir", type=Path, default=Path("export"))
    p.add_argument("--tolerance", type=float, default=1e-5,
                   help="max |ONNX - PyTorch| difference of the action and v_hat on inputs recorded from the policy")
    p.add_argument("--check-robots", type=int, default=8,
                   help="robots whose observations (4 s on 10 cm stairs, every 20 steps) check the ONNX file")
    p.add_argument("--weights", choices=WEIGHTS, default="auto", help=WEIGHTS_HELP)
    args = p.parse_args()
    if not args.checkpoint.exists():
        raise SystemExit(f"checkpoint {args.checkpoint} does not exist")
    if not (1 <= args.check_robots <= 4096):
        raise SystemExit(f"--check-robots must be in [1, 4096], got {args.check_robots}")
    try:
        state, cfg, weights = read_policy(args.checkpoint, args.weights)
    except ValueError as e:                       # --weights ema on a checkpoint without an average
        raise SystemExit(str(e)) from None
    print(f"weights: {weights}")
    paths = export(cfg, state, args.out_dir, weights=weights)
    recorded = recorded_inputs(cfg, state, num_robots=args.check_robots)
    err = check_onnx(cfg, state, paths["onnx"], inputs=recorded)
    random_batch = 8
    err_random = check_onnx(cfg, state, paths["onnx"], batch=random_batch)
    for k, v in paths.items():
        print(f"{k:>12}: {v}")
    print(f"on {recorded[0].shape[0]} inputs recorded from the policy on 10 cm stairs: "
          f"ONNX vs PyTorch max |difference| (action, v_hat) = {err:.2e} (tolerance {args.tolerance:.0e})")
    print(f"on {random_batch} standard-normal inputs (off the robot's distribution, actions up to 10-25): "
          f"{err_random:.2e}")
    if err > args.tolerance:
        raise SystemExit("ONNX export does not reproduce PyTorch within tolerance")


if __name__ == "__main__":
    main()
