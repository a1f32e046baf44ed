"""Cost of the DreamWaQ++ networks on CPU: deployed latency and PPO-update cost, against blind DreamWaQ.

1. Deployed path (encoders + actor, batch 1, one thread): eager and ``torch.jit.trace``, median of many runs.
2. Training cost: forward + backward of a representative loss (PPO surrogate + value + estimation + both VAEs +
   contrastive) for one PPO minibatch, DreamWaQ++ against blind DreamWaQ, paper widths and ``cpu_context_cfg``;
   also with the PointNet features stored at rollout time (``extero_features``: the PointNet leaves the minibatch
   loop and is trained once per iteration).
3. Sweep: points per scan P (K scans) x PointNet widths, as estimated iteration ratios.
4. The estimate of the whole training iteration (rollout + update), DreamWaQ++ / blind, from the numbers above
   and the env costs of docs/reference.md, "Measured costs" (flags below); the target is <= 2.5x.

Timings are min and median over repeats; the machine is shared, so take the min as the cost and treat all figures
as provisional. Run: ``python benchmarks/inference.py`` (``--quick`` for a short run).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from dataclasses import replace

import torch
from torch import Tensor, nn

from dwqpp.modules import (
    Actor,
    ActorCriticCfg,
    ContextCfg,
    Critic,
    DeployedPolicy,
    DreamWaQEncoder,
    DreamWaQppEncoder,
    HeightEncoder,
    PolicyModule,
    cpu_context_cfg,
    dreamwaq_cfg,
)

PRIV_DIM = 48  # privileged state size used here (the env's exact D_priv changes nothing measurable)


def timeit(fn: Callable[[], object], repeats: int, warmup: int = 2) -> tuple[float, float]:
    """(min, median) wall time of ``fn`` in ms."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t0) * 1e3)
    return min(ts), statistics.median(ts)


def inputs(n: int, cfg: ContextCfg, points: int, generator: torch.Generator) -> dict[str, Tensor]:
    """Random batch with the observation layout (masks ~10 % invalid)."""
    g = generator
    return {
        "proprio": torch.randn(n, cfg.proprio_dim, generator=g),
        "proprio_history": torch.randn(n, cfg.history, cfg.proprio_dim, generator=g),
        "memory_points": torch.randn(n, points, 3, generator=g),
        "memory_mask": torch.rand(n, points, generator=g) > 0.1,
        "v_true": torch.randn(n, 3, generator=g),
        "boot_mask": torch.rand(n, 1, generator=g) > 0.5,
        "action": torch.randn(n, 12, generator=g),
        "adv": torch.randn(n, generator=g),
        "privileged": torch.randn(n, PRIV_DIM, generator=g),
        "height_scan": torch.randn(n, cfg.height_dim, generator=g),
        "o_next": torch.randn(n, cfg.proprio_dim, generator=g),
    }


def kl(mu: Tensor, sigma: Tensor) -> Tensor:
    """KL(N(mu, sigma) || N(0, I)), mean over dims (docs/reference.md, "KL reduction")."""
    return (0.5 * (mu.pow(2) + sigma.pow(2) - 1.0) - sigma.clamp(min=1e-6).log()).mean()


def make_nets(cfg: ContextCfg, ac: ActorCriticCfg, blind: bool) -> tuple[nn.Module, Critic, HeightEncoder | None]:
    """Policy module, critic and (DreamWaQ++ only) height encoder."""
    critic = Critic(PRIV_DIM, cfg.height_dim, ac)
    if blind:
        return PolicyModule(DreamWaQEncoder(cfg), Actor(cfg.z_p, ac)), critic, None
    return PolicyModule(DreamWaQppEncoder(cfg), Actor(cfg.z_pe, ac)), critic, HeightEncoder(cfg.height_dim, cfg.z_pe)


def train_step(
    policy: nn.Module, critic: Critic, h_enc: HeightEncoder | None, b: dict[str, Tensor], chunk: int
) -> None:
    """Forward + backward of the summed losses of one PPO minibatch (representative, not the objectives code).

    The minibatch is processed in sub-batches of ``chunk`` rows with gradient accumulation (same gradient as one
    pass for mean losses; the activations then stay in cache). ``b["extero_features"]``, when present, stands for
    PointNet features stored at rollout time (the PointNet is then skipped).
    """
    n = b["proprio"].shape[0]
    for i in range(0, n, chunk):
        c = {k: v[i : i + chunk] for k, v in b.items()}
        if h_enc is None:
            out = policy(c["proprio"], c["proprio_history"], c["v_true"], c["boot_mask"])
        else:
            out = policy(c["proprio"], c["proprio_history"], c["v_true"], c["boot_mask"],
                         memory_points=c["memory_points"], memory_mask=c["memory_mask"],
                         extero_features=c.get("extero_features"))  # fmt: skip
        logp = torch.distributions.Normal(out.loc, out.scale).log_prob(c["action"]).sum(-1)
        loss = -(logp * c["adv"]).mean() + critic(c["privileged"], c["height_scan"]).pow(2).mean()
        loss = loss + (out.v_hat - c["v_true"]).pow(2).mean() + (out.o_next_hat - c["o_next"]).pow(2).mean()
        loss = loss + kl(out.mu_p, out.sigma_p)
        if h_enc is not None:
            loss = loss + (out.h_hat - c["height_scan"]).pow(2).mean() + kl(out.mu_pe, out.sigma_pe)
            loss = loss + (out.z_pe - h_enc(c["height_scan"])).pow(2).mean()
        (loss * (c["proprio"].shape[0] / n)).backward()


def rollout_step(policy: nn.Module, b: dict[str, Tensor], blind: bool) -> None:
    """Policy inference for a rollout step (no grad)."""
    with torch.no_grad():
        if blind:
            policy(b["proprio"], b["proprio_history"], b["v_true"], b["boot_mask"])
        else:
            policy(b["proprio"], b["proprio_history"], b["v_true"], b["boot_mask"], memory_points=b["memory_points"],
                   memory_mask=b["memory_mask"])


def measure(
    cfg: ContextCfg, blind: bool, points: int, args: argparse.Namespace, gen: torch.Generator, one_chunk: bool = False
) -> dict[str, float]:
    """fwd+bwd per minibatch (end-to-end and, DreamWaQ++, with stored PointNet features), rollout inference [ms].

    ``one_chunk``: time one sub-batch of ``args.chunk`` rows and multiply by batch / chunk (the chunked minibatch is
    that many identical sub-steps), to keep the sweep short.
    """
    ac = ActorCriticCfg(actor_hidden=args.ac_hidden, critic_hidden=args.ac_hidden)
    policy, critic, h_enc = make_nets(cfg, ac, blind)
    n = args.chunk if one_chunk else args.batch
    b, br = inputs(n, cfg, points, gen), inputs(args.envs, cfg, points, gen)
    out = {"fb": timeit(lambda: train_step(policy, critic, h_enc, b, args.chunk), args.repeats, warmup=1)}
    if not blind:
        with torch.no_grad():
            feats = policy.encoder.encode_memory(b["memory_points"], b["memory_mask"])  # [N, F]
        bs = {**b, "extero_features": feats}
        out["fb_stored"] = timeit(lambda: train_step(policy, critic, h_enc, bs, args.chunk), args.repeats, warmup=1)
    scale = args.batch / n
    out = {k: (v[0] * scale, v[1] * scale) for k, v in out.items()}
    out["ro"] = timeit(lambda: rollout_step(policy, br, blind), args.repeats, warmup=1)
    return {k: v[0] for k, v in out.items()} | {k + "_median": v[1] for k, v in out.items()}


def iteration_s(m: dict[str, float], args: argparse.Namespace, blind: bool, stored: bool = False) -> float:
    """Estimated training iteration [s]: rollout (env + scans + networks) + the PPO update.

    ``stored``: the minibatches reuse the PointNet features stored at rollout time, and one extra end-to-end
    minibatch per iteration trains the PointNet (auxiliary losses + PPO).
    """
    rollout = args.steps * (args.env_ms + m["ro"] + (0.0 if blind else args.scan_ms))
    update = args.minibatches * m["fb_stored"] + m["fb"] if stored else args.minibatches * m["fb"]
    return (rollout + update) / 1e3


def deployed_latency(args: argparse.Namespace, gen: torch.Generator) -> None:
    """Section 1: batch-1 latency on one thread."""
    torch.set_num_threads(1)
    print(f"\n== 1. deployed policy, batch 1, 1 thread, median of {args.runs} runs [ms] ==")
    ac = ActorCriticCfg()
    rows = [
        ("DreamWaQ++ paper widths", ContextCfg(), False),
        ("DreamWaQ++ cpu_context_cfg", cpu_context_cfg(), False),
        ("DreamWaQ blind (MLP CENet)", dreamwaq_cfg(), True),
    ]
    for name, cfg, blind in rows:
        b = inputs(1, cfg, args.points_per_scan * args.scans, gen)
        if blind:
            net: nn.Module = DeployedPolicy(DreamWaQEncoder(cfg), Actor(cfg.z_p, ac)).eval()
            ex: tuple[Tensor, ...] = (b["proprio"], b["proprio_history"])
        else:
            net = DeployedPolicy(DreamWaQppEncoder(cfg), Actor(cfg.z_pe, ac)).eval()
            ex = (b["proprio"], b["proprio_history"], b["memory_points"], b["memory_mask"])
        with torch.no_grad():
            traced = torch.jit.trace(net, ex)
            eager = timeit(lambda net=net, ex=ex: net(*ex), args.runs, warmup=20)[1]
            jit = timeit(lambda traced=traced, ex=ex: traced(*ex), args.runs, warmup=20)[1]
        kp = 0 if blind else args.points_per_scan * args.scans
        print(f"{name:32s} K*P={kp:4d}  eager {eager:6.3f}  trace {jit:6.3f}")


def training_cost(args: argparse.Namespace, gen: torch.Generator) -> dict[str, float]:
    """Sections 2 and 4: one PPO minibatch, DreamWaQ++ against blind DreamWaQ, and the iteration estimate."""
    torch.set_num_threads(args.threads)
    pts = args.points_per_scan * args.scans
    print(f"\n== 2. one PPO minibatch N={args.batch} (sub-batches of {args.chunk}), K*P={pts}, {args.threads} "
          f"threads, actor/critic {args.ac_hidden}: fwd+bwd [ms, min/median]; rollout at N={args.envs} ==")  # fmt: skip
    rows = [
        ("DreamWaQ blind (MLP CENet)", dreamwaq_cfg(), True),
        ("DreamWaQ++ cpu_context_cfg", cpu_context_cfg(), False),
        ("DreamWaQ++ cpu_context_cfg conf=none", replace(cpu_context_cfg(), confidence="none"), False),
    ]
    if not args.quick:
        rows.append(("DreamWaQ++ paper widths", ContextCfg(), False))
    res = {}
    for name, cfg, blind in rows:
        m = res[name] = measure(cfg, blind, pts, args, gen)
        stored = "" if blind else f"   stored z^e feats {m['fb_stored']:6.1f} / {m['fb_stored_median']:6.1f}"
        print(f"{name:38s} fwd+bwd {m['fb']:7.1f} / {m['fb_median']:7.1f}   rollout {m['ro']:6.1f}{stored}", flush=True)
    blind_name = rows[0][0]
    t_blind = iteration_s(res[blind_name], args, blind=True)
    print(f"\n== 4. estimated iteration: {args.steps} steps x ({args.env_ms} ms env [+ {args.scan_ms} ms scans] + "
          f"networks) + {args.minibatches} minibatches (env costs: docs/reference.md, "
          "'Measured costs') ==")  # fmt: skip
    print(f"{blind_name:38s} {t_blind:6.2f} s")
    for name, m in res.items():
        if name != blind_name:
            t, ts = iteration_s(m, args, False), iteration_s(m, args, False, stored=True)
            print(f"{name:38s} end-to-end {t:6.2f} s ({t / t_blind:4.2f}x)   stored z^e feats {ts:6.2f} s "
                  f"({ts / t_blind:4.2f}x)")  # fmt: skip
    return res[blind_name]


def pointnet_sweep(args: argparse.Namespace, gen: torch.Generator, blind: dict[str, float]) -> None:
    """Section 3: the DreamWaQ++ stack (cpu_context_cfg mixers) over P and PointNet widths, as iteration ratios."""
    torch.set_num_threads(args.threads)
    t_blind = iteration_s(blind, args, blind=True)
    print(f"\n== 3. sweep, K={args.scans}, cpu_context_cfg mixers: fwd+bwd per minibatch [ms] (one sub-batch of "
          f"{args.chunk} x {args.batch // args.chunk}); iteration / blind: end-to-end, stored z^e ==")  # fmt: skip
    ps = (16, 32, 64) if args.quick else (16, 32, 48, 64, 96, 192)
    widths = ((16, 32), (32, 64)) if args.quick else ((8, 16), (16, 32), (32, 64), (64, 128))  # 3-a-b
    print(f"{'widths':10s} " + " ".join(f"{f'P={p}':>22s}" for p in ps))
    for w in widths:
        cells = []
        for p in ps:
            m = measure(replace(cpu_context_cfg(), point_widths=w), False, args.scans * p, args, gen, one_chunk=True)
            r, rs = iteration_s(m, args, False) / t_blind, iteration_s(m, args, False, stored=True) / t_blind
            cells.append(f"{m['fb']:7.0f} {r:5.2f}x {rs:5.2f}x")
        print(f"{w!s:10s} " + " ".join(f"{c:>22s}" for c in cells), flush=True)


def main() -> None:
    """Parse flags and run the three sections."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer runs and a smaller sweep")
    ap.add_argument("--runs", type=int, default=500, help="batch-1 latency runs")
    ap.add_argument("--repeats", type=int, default=5, help="repeats of each training-cost measurement")
    ap.add_argument("--points-per-scan", type=int, default=16, help="P for sections 1-2 (the CPU preset: 16)")
    ap.add_argument("--scans", type=int, default=5, help="K, scans in the memory")
    ap.add_argument("--batch", type=int, default=6144, help="PPO minibatch")
    ap.add_argument("--chunk", type=int, default=1024, help="sub-batch of the minibatch (gradient accumulation)")
    ap.add_argument("--envs", type=int, default=1024, help="robots per rollout step")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--ac-hidden", type=int, nargs="+", default=[256, 128, 64], help="actor/critic widths (CPU preset)")
    ap.add_argument("--steps", type=int, default=24, help="rollout steps per iteration")
    ap.add_argument("--minibatches", type=int, default=20, help="epochs x minibatches")
    ap.add_argument("--env-ms", type=float, default=34.0, help="physics + env glue per step at N=1024 [ms]")
    ap.add_argument("--scan-ms", type=float, default=28.0, help="depth scan (10 Hz) per policy step [ms]")
    ap.add_argument("--sections", type=int, nargs="+", default=[1, 2, 3])
    args = ap.parse_args()
    args.ac_hidden = tuple(args.ac_hidden)
    if args.quick:
        args.runs, args.repeats = 200, 3
    gen = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    if 1 in args.sections:
        deployed_latency(args, gen)
    if 2 in args.sections or 3 in args.sections:
        blind = training_cost(args, gen)
        if 3 in args.sections:
            pointnet_sweep(args, gen, blind)


if __name__ == "__main__":
    main()
