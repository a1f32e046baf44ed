"""Export a trained policy's deployed path (encoders + actor) to TorchScript and ONNX, with a contract JSON.

    python recipes/export.py runs/dreamwaqpp/checkpoint.pt --out-dir export/
"""

from __future__ import annotations

import argparse
from pathlib import Path

from dwqpp.training.checkpoint import load_policy_state
from dwqpp.training.export import check_onnx, export


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", type=Path)
    p.add_argument("--out-dir", type=Path, default=Path("export"))
    p.add_argument("--tolerance", type=float, default=1e-5, help="max |ONNX - PyTorch| action difference")
    args = p.parse_args()
    if not args.checkpoint.exists():
        raise SystemExit(f"checkpoint {args.checkpoint} does not exist")
    state, cfg = load_policy_state(args.checkpoint)
    paths = export(cfg, state, args.out_dir)
    err = check_onnx(cfg, state, paths["onnx"])
    for k, v in paths.items():
        print(f"{k:>12}: {v}")
    print(f"ONNX vs PyTorch max |action difference| = {err:.2e} (tolerance {args.tolerance:.0e})")
    if err > args.tolerance:
        raise SystemExit("ONNX export does not reproduce PyTorch within tolerance")


if __name__ == "__main__":
    main()
