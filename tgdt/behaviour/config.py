"""Settings of a behaviour-policy training run; kept free of torch so the CLI starts fast."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SACConfig:
    family: str  # cheetah_dir | cheetah_vel | ant_dir
    total_steps: int = 200_000  # environment steps, over all parallel environments
    seed: int = 0  # seeds torch, numpy and every environment reset
    num_envs: int = 4  # environments stepped together (batched policy inference)
    hidden: int = 128  # width of the actor's and each critic's two hidden layers
    buffer_size: int = 1_000_000  # replay capacity (transitions); capped at total_steps
    batch_size: int = 256  # transitions per gradient update
    gamma: float = 0.99  # discount
    tau: float = 0.005  # target-critic Polyak rate
    actor_lr: float = 3e-4  # Adam learning rate of the actor and the temperature
    critic_lr: float = 1e-3  # Adam learning rate of the critics
    learning_starts: int = 5_000  # uniform-random actions before the first update
    updates_per_step: float = 1.0  # critic updates per environment step
    actor_every: int = 2  # actor (and temperature) update every this many critic updates
    eval_every: int = 10_000  # environment steps between evaluations and checkpoints
    eval_episodes: int = 1  # per task
    threads: int = 1  # torch intra-op threads (2 cores: run two families side by side)
