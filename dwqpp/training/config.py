"""Training configuration (frozen dataclasses); the presets are in ``training/presets.py``."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Annotated

import tyro

from dwqpp import keys
from dwqpp.envs.commands import CommandCfg
from dwqpp.envs.quadruped import QuadrupedCfg
from dwqpp.envs.rewards import RewardCfg
from dwqpp.modules.actor_critic import ActorCriticCfg
from dwqpp.modules.context import ContextCfg, cpu_context_cfg, dreamwaq_cfg
from dwqpp.objectives.dreamwaqpp_loss import DreamWaQppLossCfg, dreamwaq_loss_cfg
from dwqpp.objectives.fused_loss import PRECISIONS
from dwqpp.objectives.reward_curriculum import RewardCurriculumCfg
from dwqpp.transforms.delay import DelayCfg
from dwqpp.transforms.history import HistoryCfg
from dwqpp.transforms.memory import MemoryCfg
from dwqpp.transforms.point_noise import PointNoiseCfg
from dwqpp.transforms.proprio_noise import ProprioNoiseCfg
from dwqpp.transforms.roll_drop import RollDropCfg
from dwqpp.transforms.sensor_bias import SensorBiasCfg

COLLECTORS = ("local", "ray")     # TrainCfg.collector


@dataclass(frozen=True, kw_only=True)
class PPOCfg:
    """PPO schedule (legged_gym / rsl_rl defaults, docs/reference.md, "PPO settings"); loss coefficients live in
    ``loss.ppo``."""

    steps_per_env: int = 24          # T, rollout length per iteration
    epochs: int = 5
    minibatches: int = 4
    # minibatches are processed in sub-batches of this size (gradient accumulation): the PointNet's activations then
    # stay in cache (about 1.4x faster on CPU)
    chunk: int = 1024
    lr: float = 1e-3                 # Adam step size (the starting one when desired_kl > 0)
    desired_kl: float = 0.01         # adaptive learning rate on the approximate KL; 0 keeps lr fixed
    # trust-region guard: a minibatch measuring KL(rollout policy || policy now) above this undoes the last optimizer
    # step and ends the iteration's update; 0 = off
    max_kl: float = 0.0
    gamma: float = 0.99              # discount
    lmbda: float = 0.95              # GAE lambda
    max_grad_norm: float = 1.0
    # the update's loss on plain tensors (objectives/fused_loss.py); False: the TorchRL LossModule path (ClipPPOLoss
    # over tensordicts), the same numbers, slower
    fused: bool = True
    compile: bool = False            # torch.compile the actor and critic networks of the fused update (inductor)
    # bf16: the fused update's networks in bf16 mixed precision (objectives/fused_loss.py), native-bf16 hardware only
    precision: str = "fp32"
    # weight average for evaluate/export/play: 0 off, 0.99 = mean age 99 iterations (training/averaging.py; PPO's own
    # iterates are left as they are)
    ema_decay: float = 0.0

    def __post_init__(self) -> None:
        for name in ("steps_per_env", "epochs", "minibatches", "chunk"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not (0.0 < self.lr <= 1.0):
            raise ValueError(f"lr must be in (0, 1], got {self.lr}")
        if not (0.0 <= self.desired_kl <= 1.0):
            raise ValueError(f"desired_kl must be in [0, 1], got {self.desired_kl}")
        if not (0.0 <= self.max_kl <= 100.0):
            raise ValueError(f"max_kl must be in [0, 100] (0 = off), got {self.max_kl}")
        if not (0.0 < self.gamma <= 1.0) or not (0.0 <= self.lmbda <= 1.0):
            raise ValueError(f"gamma must be in (0, 1] and lmbda in [0, 1], got {self.gamma}, {self.lmbda}")
        if self.max_grad_norm <= 0:
            raise ValueError(f"max_grad_norm must be > 0, got {self.max_grad_norm}")
        if not (0.0 <= self.ema_decay < 1.0):
            raise ValueError(f"ema_decay must be in [0, 1) (0 = off), got {self.ema_decay}")
        if self.compile and not self.fused:
            raise ValueError("compile=True compiles the fused update: set fused=True too (or compile=False)")
        if self.precision not in PRECISIONS or (self.precision != "fp32" and not self.fused):
            raise ValueError(f"precision must be one of {PRECISIONS}, bf16 with fused=True (the fused update's), got "
                             f"{self.precision!r} with fused={self.fused}")


@dataclass(frozen=True, kw_only=True)
class ObsPipelineCfg:
    """The paper's observation pipeline (DreamWaQ++ Sec. Hierarchical Exteroceptive Memory, Adversarial Obs.)."""

    delay: DelayCfg = DelayCfg()
    proprio_noise: ProprioNoiseCfg = ProprioNoiseCfg()
    history: HistoryCfg = HistoryCfg()
    sensor_bias: SensorBiasCfg = SensorBiasCfg()
    point_noise: PointNoiseCfg = PointNoiseCfg()
    # Eq. 3 integrates the estimator's velocity v_hat; without a policy (scripted runs) the ground truth
    memory: MemoryCfg = MemoryCfg(velocity_key=keys.V_HAT, fallback_velocity_key=keys.BASE_LIN_VEL)
    roll_drop: RollDropCfg = RollDropCfg()


@dataclass(frozen=True, kw_only=True)
class Phase:
    """One phase of a schedule: the recipe's flags for it and the iteration at which it ends."""

    name: str
    until: int                        # the phase trains up to this iteration (counted over the whole run)
    flags: tuple[str, ...] = ()       # command-line flags of the training recipe for this phase

    def __post_init__(self) -> None:
        if self.until < 1:
            raise ValueError(f"phase {self.name!r}: until must be >= 1, got {self.until}")
        for flag in ("--resume", "--iterations", "--out-dir", "--preset", "--seed"):
            if flag in self.flags:
                raise ValueError(f"phase {self.name!r}: {flag} is set by the schedule or the command line, not a "
                                 "phase")


@dataclass(frozen=True, kw_only=True)
class TrainCfg:
    """One training run. ``python recipes/dreamwaqpp.py --help`` lists every field."""

    # CPU budget choices (docs/deviations.md, "Rewards of the CPU preset"): the total is not clipped at 0 (clipping
    # erased the learning signal under exploration noise) and a fall costs once instead; forward-biased commands (the
    # evaluation protocol's).
    env: QuadrupedCfg = QuadrupedCfg(num_envs=512, rewards=RewardCfg(feet_air_time=1.0, only_positive=False,
                                                                     termination=-50.0),
                                     commands=CommandCfg(lin_vel_x=(0.0, 1.0), lin_vel_y=(-0.3, 0.3),
                                                         yaw_rate=(-0.5, 0.5)))
    obs: ObsPipelineCfg = ObsPipelineCfg()
    context: ContextCfg = field(default_factory=cpu_context_cfg)
    actor_critic: ActorCriticCfg = ActorCriticCfg(init_std=1.0, actor_hidden=(256, 128, 64),
                                                  critic_hidden=(256, 128, 64))   # 2x cheaper update on CPU
    loss: DreamWaQppLossCfg = DreamWaQppLossCfg()
    # fixed lr: the KL-adaptive schedule fell to 1e-5 and stalled; the trust-region guard instead: a run without it
    # diverged after iteration-mean KLs of 0.24, 0.62, 817; with it, 873 iterations had largest minibatch KLs of
    # 0.04-0.58 (mostly 0.05-0.13) and it fired in 7 (docs/deviations.md, "Learning rate", "Trust-region guard");
    # the update compiled (about a minute at the start)
    ppo: PPOCfg = PPOCfg(desired_kl=0.0, max_kl=0.3, compile=True)
    reward_curriculum: RewardCurriculumCfg = RewardCurriculumCfg()
    blind: bool = False              # DreamWaQ baseline: no exteroception at all
    # eps scale of the rollout latents: 1 = z ~ N(mu, sigma) (paper), 0 = z = mu: sampled latents collapsed to the prior
    # under beta = 5 and beta_e -> 10 and the actor then read noise (docs/deviations.md); the means keep information
    latent_noise: float = 0.0
    iterations: int = 1500           # PPO iterations (each = num_envs * steps_per_env frames)
    seed: int = 0
    out_dir: str = "runs/dreamwaqpp"
    checkpoint_every: int = 25       # iterations between checkpoints (the last one is always written)
    keep_every: int = 0              # keep checkpoint_itNNNNN.pt every this many iterations; 0 = none
    # also keep checkpoint_it{iteration:05d}.pt when this call ends (iterations or max_minutes reached): a phase's end,
    # to branch other runs from it later
    keep_at_end: bool = False
    resume: bool = False             # continue from out_dir/checkpoint.pt (checkpoint.prev.pt if that is unreadable)
    fresh_if_missing: bool = False   # with resume: start a new run when out_dir holds no checkpoint (else an error)
    resume_override: bool = False    # with resume: accept sizes (robots, steps, networks) other than the checkpoint's
    # torch intra-op threads (0 = torch's default, one per core): the PPO update and the env's tensor glue; physics uses
    # MuJoCo's own threads between them
    torch_threads: int = 0
    max_minutes: float = 0.0         # stop (after a checkpoint) when the wall time exceeds this; 0 = no limit
    collector: str = "local"         # "local": one process; "ray": TorchRL's RayCollector (training/collect.py)
    ray_workers: int = 2             # W Ray workers, each with num_envs / W robots (collector="ray")
    ray_address: str = ""            # "": a private Ray on loopback; else ray.init(address=...), e.g. "auto"
    # phases of the run, each its own recipe flags up to an iteration (training/schedule.py); () = one phase. Set by
    # presets (training/presets.py), not on the command line
    schedule: Annotated[tuple[Phase, ...], tyro.conf.Suppress] = ()

    def __post_init__(self) -> None:
        if self.iterations < 1:
            raise ValueError(f"iterations must be >= 1, got {self.iterations}")
        if self.checkpoint_every < 1:
            raise ValueError(f"checkpoint_every must be >= 1, got {self.checkpoint_every}")
        if self.keep_every < 0:
            raise ValueError(f"keep_every must be >= 0 (0 = none), got {self.keep_every}")
        if not (0 <= self.torch_threads <= 256):
            raise ValueError(f"torch_threads must be in [0, 256] (0 = torch's default), got {self.torch_threads}")
        if not (0.0 <= self.latent_noise <= 1.0):
            raise ValueError(f"latent_noise must be in [0, 1], got {self.latent_noise}")
        if self.max_minutes < 0:
            raise ValueError(f"max_minutes must be >= 0, got {self.max_minutes}")
        if self.collector not in COLLECTORS:
            raise ValueError(f"collector must be one of {COLLECTORS}, got {self.collector!r}")
        if self.ray_workers < 1:
            raise ValueError(f"ray_workers must be >= 1, got {self.ray_workers}")
        if self.collector == "ray" and self.env.num_envs % self.ray_workers:
            raise ValueError(f"collector='ray' splits env.num_envs ({self.env.num_envs}) evenly over ray_workers "
                             f"({self.ray_workers}); choose a divisor")
        if self.blind == self.env.camera:
            raise ValueError(f"blind={self.blind} needs env.camera={not self.blind}, got env.camera={self.env.camera}")
        if self.context.history != self.obs.history.length:
            raise ValueError(f"context.history ({self.context.history}) must equal obs.history.length "
                             f"({self.obs.history.length})")
        if not self.blind and self.context.memory_scans != self.obs.memory.num_scans:
            raise ValueError(f"context.memory_scans ({self.context.memory_scans}) must equal obs.memory.num_scans "
                             f"({self.obs.memory.num_scans})")
        mb = self.env.num_envs * self.ppo.steps_per_env // self.ppo.minibatches
        if mb < 2:
            raise ValueError(f"a minibatch must hold >= 2 samples (num_envs * steps_per_env / minibatches = {mb})")
        unknown = [n for n in self.reward_curriculum.terms if n not in self.env.rewards.term_names]
        if unknown:
            raise ValueError(f"reward_curriculum.terms: {unknown[0]!r} is not a reward term of env.rewards (terms: "
                             f"{', '.join(self.env.rewards.term_names)})")

    def style_weights(self) -> dict[str, float]:
        """w_0 of the reward curriculum's terms: their weights in ``env.rewards`` (Eq. 15)."""
        return {n: getattr(self.env.rewards, n) for n in self.reward_curriculum.terms}

    @property
    def frames_per_iteration(self) -> int:
        return self.env.num_envs * self.ppo.steps_per_env


def blind(cfg: TrainCfg) -> TrainCfg:
    """The blind DreamWaQ variant of a config: no camera, CENet with the MLP backbone, no exteroceptive losses."""
    ctx = dataclasses.replace(dreamwaq_cfg(), history=cfg.context.history)
    return dataclasses.replace(cfg, blind=True, env=dataclasses.replace(cfg.env, camera=False), context=ctx,
                               loss=dreamwaq_loss_cfg())
