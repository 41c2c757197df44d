"""Task-oracle DT: the DT told the true task parameter, as one extra token before its steps.

The reference for perfect task inference, not a competitor: where TG-DT must read the goal from a
description, the oracle is handed it (:func:`task_vector`): the goal velocity (Cheetah-vel), the
direction +-1 (Cheetah-dir), the goal angle as (cos, sin) (Ant-dir), the task type as a one-hot over
Meta-World's 50 MT50 types (ML10, ML45). Meta-World's per-episode goal position (one of 50
variations of each type) is not part of it: the suites do not expose it outside the environment,
and the test tasks are unseen *types*, whose one-hot slot the oracle never trained on, so on
Meta-World it is an oracle in name only and is reported as such.
"""

from __future__ import annotations

import numpy as np
import torch

from tgdt.baselines.trunk import DTBaseline

MT50_TYPES = 50  # Meta-World task ids are indices into its MT50 list


def task_vector(suite, task: int) -> np.ndarray:
    """The task parameter of ``task`` as the oracle reads it (float32)."""
    if suite.has_goal_vector:
        return np.array(suite.goal_vector(task), np.float32)
    suite.check_task(task)
    name = suite.parameter_name
    if name == "env_name":
        out = np.zeros(MT50_TYPES, np.float32)
        out[task] = 1.0
        return out
    raise ValueError(f"no task vector for parameter {name!r} of {suite.name}")


def task_dim(benchmark: str) -> int:
    from tgdt.tasks import load_suite

    suite = load_suite(benchmark)
    return len(task_vector(suite, suite.train_tasks[0]))


class OracleDTModule(DTBaseline):
    def __init__(self, state_dim: int, act_dim: int, benchmark: str, context_length: int = 20, width: int = 128,
                 layers: int = 3, heads: int = 1, dropout: float = 0.1, attention_dropout: float = 0.1,
                 lr: float = 1e-4, weight_decay: float = 1e-4, warmup_steps: int = 10_000,
                 lr_schedule: str = "constant", min_lr_ratio: float = 0.1, eval_episodes: int = 50,
                 eval_seed: int = 0, eval_max_envs: int | None = None, eval_precision: str = "32",
                 eval_tasks: list[int] | None = None, zero_shot_target: str = "expert_mean", ema_decay: float = 0.0):
        """
        Args:
            benchmark: the benchmark whose task parameters the oracle reads (sets the token's input size).
            The other options are TG-DT's of the same names (:class:`tgdt.model.lightning.TGDTModule`).
        """
        options = dict(locals())
        for name in ("self", "__class__", "benchmark"):
            options.pop(name)
        super().__init__(**options, task_dim=task_dim(benchmark))

    def _vectors(self, tasks) -> torch.Tensor:
        suite = self.evaluation_suite()
        return torch.from_numpy(np.stack([task_vector(suite, int(t)) for t in tasks])).to(self.device)

    def batch_prefix(self, batch: dict):
        return self.model.prefix(task=self._vectors(batch["task"].tolist()))

    def policy_prefix(self, texts: list[str]):
        return self.model.prefix(task=self._vectors(self.test_task_of(texts)))
