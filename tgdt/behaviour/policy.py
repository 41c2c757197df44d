"""The behaviour policy: a small task-conditioned Gaussian MLP that the offline datasets come from.

The task parameter is given to the behaviour policy only (as ``task_features``), never to the
datasets, which keep the plain observation: the offline learner must find the task from text.
A policy is a plain ``state_dict`` of tensors plus a few numbers, so it is saved as safetensors.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0  # CleanRL's SAC bounds: keeps exploration noise sane


def task_features(family: str, parameter: float) -> np.ndarray:
    """What the behaviour policy is told about its task (scaled to about [-1, 1] .. [0, 3])."""
    if family == "cheetah_dir":
        return np.array([parameter], dtype=np.float32)  # +1 / -1
    if family == "cheetah_vel":
        return np.array([parameter], dtype=np.float32)  # goal velocity, 0.075 .. 3.0
    if family == "ant_dir":
        return np.array([math.cos(parameter), math.sin(parameter)], dtype=np.float32)  # angle on the circle
    raise ValueError(f"no trained behaviour policy for family {family!r}; families: cheetah_dir, cheetah_vel, ant_dir")


@dataclass(frozen=True)
class PolicySpec:
    """Shapes of a behaviour policy; stored in the safetensors metadata."""

    family: str
    obs_dim: int
    task_dim: int
    act_dim: int
    hidden: int = 128


class GaussianActor(nn.Module):
    """tanh-squashed Gaussian policy over (observation, task features)."""

    def __init__(self, spec: PolicySpec):
        super().__init__()
        self.spec = spec
        self.body = nn.Sequential(
            nn.Linear(spec.obs_dim + spec.task_dim, spec.hidden),
            nn.ReLU(),
            nn.Linear(spec.hidden, spec.hidden),
            nn.ReLU(),
        )
        self.mean = nn.Linear(spec.hidden, spec.act_dim)
        self.log_std = nn.Linear(spec.hidden, spec.act_dim)

    def forward(self, obs_and_task: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.body(obs_and_task)
        log_std = torch.tanh(self.log_std(h))
        log_std = LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (log_std + 1)
        return self.mean(h), log_std

    def sample(self, obs_and_task: torch.Tensor, generator: torch.Generator | None = None):
        """Sampled action in [-1, 1], its log-probability, and the deterministic (mean) action."""
        mean, log_std = self(obs_and_task)
        std = log_std.exp()
        noise = torch.randn(mean.shape, generator=generator, dtype=mean.dtype)
        pre_tanh = mean + std * noise
        action = torch.tanh(pre_tanh)
        normal_log_prob = -0.5 * noise.pow(2) - log_std - 0.5 * math.log(2 * math.pi)
        log_prob = (normal_log_prob - torch.log(1 - action.pow(2) + 1e-6)).sum(-1, keepdim=True)
        return action, log_prob, torch.tanh(mean)


def save_actor(actor: GaussianActor, path, extra: dict[str, str] | None = None) -> None:
    """Write the actor as safetensors, its spec (and ``extra``) in the metadata; atomic."""
    from tgdt.utils.io import atomic_path
    from safetensors.torch import save_file

    metadata = {k: str(v) for k, v in asdict(actor.spec).items()} | (extra or {})
    with atomic_path(path) as tmp:
        save_file({k: v.contiguous() for k, v in actor.state_dict().items()}, str(tmp), metadata=metadata)


def load_actor(path) -> tuple[GaussianActor, dict[str, str]]:
    """Load an actor written by :func:`save_actor`; returns it (eval mode) and its metadata."""
    from safetensors import safe_open

    with safe_open(str(path), framework="pt") as f:
        metadata = f.metadata()
        state = {k: f.get_tensor(k) for k in f.keys()}
    spec = PolicySpec(
        family=metadata["family"],
        obs_dim=int(metadata["obs_dim"]),
        task_dim=int(metadata["task_dim"]),
        act_dim=int(metadata["act_dim"]),
        hidden=int(metadata["hidden"]),
    )
    actor = GaussianActor(spec)
    actor.load_state_dict(state)
    return actor.eval(), metadata
