"""Task-conditioned SAC that trains one behaviour policy across every task of a MuJoCo family.

One run serves all tasks (2, 40 or 50): each episode draws a task uniformly, the policy and critics
see the observation plus the task's features (:func:`tgdt.behaviour.policy.task_features`). Built
for 2 CPU cores: compact 128-wide networks, ``num_envs`` environments stepped in one process with
batched inference, one critic update per ``1 / updates_per_step`` environment steps and the actor
updated every other critic update (TD3's delayed actor). SAC's choices follow CleanRL's ``sac_continuous_action``.

Along training, every ``eval_every`` steps, the run evaluates every task with sampled actions (as
the datasets will be collected), writes the actor as ``checkpoints/step_<N>.safetensors`` and a line
of ``log.jsonl``, and saves ``resume.pt`` (networks, optimisers, replay buffer, random states) so an
interrupted run continues with ``--resume``. Episodes in flight at the interruption are dropped.

    tgdt behaviour train --family cheetah_vel --total-steps 200000 --out runs/behaviour/cheetah_vel
"""

from __future__ import annotations

import copy
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from tgdt.behaviour.config import SACConfig
from tgdt.behaviour.policy import GaussianActor, PolicySpec, save_actor, task_features
from tgdt.tasks import load_suite
from tgdt.utils.io import atomic_path, write_text_atomic


class _Critic(nn.Module):
    def __init__(self, in_dim: int, hidden: int):
        super().__init__()
        self.net = nn.Sequential(nn.Linear(in_dim, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, 1))

    def forward(self, x: torch.Tensor, a: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([x, a], -1))


class _MultiTaskEnvs:
    """``n`` environments of one family; each episode of each draws a fresh task."""

    def __init__(self, family: str, n: int, rng: np.random.Generator, seed: int):
        self.suite = load_suite(family)
        self.rng = rng
        self._cache: list[dict[int, object]] = [{} for _ in range(n)]  # env per (slot, task): making one costs ~20 ms
        self.tasks = np.zeros(n, dtype=np.int64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.returns = np.zeros(n)
        self._seed = seed
        self._episodes = 0
        self.envs = [None] * n
        self.obs = np.stack([self._new_episode(i) for i in range(n)])

    def _new_episode(self, i: int) -> np.ndarray:
        task = int(self.rng.choice(self.suite.task_ids))
        env = self._cache[i].get(task)
        if env is None:
            env = self._cache[i][task] = self.suite.make_env(task).unwrapped  # the loop keeps time itself
        self.envs[i], self.tasks[i], self.steps[i], self.returns[i] = env, task, 0, 0.0
        self._episodes += 1
        obs, _ = env.reset(seed=self._seed * 1_000_003 + self._episodes)
        return obs

    def features(self) -> np.ndarray:
        return np.stack([task_features(self.suite.family, self.suite.parameters[t]) for t in self.tasks])

    def step(self, actions: np.ndarray):
        """Step all; returns next_obs (pre-reset), rewards, terminals, and finished-episode returns."""
        next_obs = np.empty_like(self.obs)
        rewards = np.empty(len(self.envs))
        terminals = np.zeros(len(self.envs), dtype=bool)
        finished = []
        for i, env in enumerate(self.envs):
            obs, reward, terminated, _, _ = env.step(actions[i])
            next_obs[i], rewards[i], terminals[i] = obs, reward, terminated
            self.steps[i] += 1
            self.returns[i] += reward
            if terminated or self.steps[i] >= self.suite.episode_length:
                finished.append(self.returns[i])
                self.obs[i] = self._new_episode(i)
            else:
                self.obs[i] = obs
        return next_obs, rewards, terminals, finished


def evaluate(actor: GaussianActor, family: str, episodes: int, seed: int) -> dict[int, list[float]]:
    """Return per task of ``episodes`` sampled-action episodes, through the data collection path."""
    from tgdt.data.collect import actor_source, collect_task

    suite = load_suite(family)
    return {
        task: [e.episode_return for e in collect_task(suite, task, [actor_source("eval", actor, suite, task)], episodes, seed, "eval")]
        for task in suite.task_ids
    }


class SACTrainer:
    def __init__(self, config: SACConfig, out: Path):
        self.cfg, self.out = config, Path(out)
        torch.set_num_threads(config.threads)
        torch.manual_seed(config.seed)
        self.rng = np.random.default_rng(config.seed)
        self.envs = _MultiTaskEnvs(config.family, config.num_envs, self.rng, config.seed)
        probe = self.envs.envs[0]
        obs_dim, act_dim = probe.observation_space.shape[0], probe.action_space.shape[0]
        task_dim = len(self.envs.features()[0])
        self.spec = PolicySpec(config.family, obs_dim, task_dim, act_dim, config.hidden)
        in_dim = obs_dim + task_dim
        self.actor = GaussianActor(self.spec)
        self.q1, self.q2 = _Critic(in_dim + act_dim, config.hidden), _Critic(in_dim + act_dim, config.hidden)
        self.q1_target, self.q2_target = copy.deepcopy(self.q1), copy.deepcopy(self.q2)
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.target_entropy = -float(act_dim)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam([*self.q1.parameters(), *self.q2.parameters()], lr=config.critic_lr)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=config.actor_lr)
        capacity = min(config.buffer_size, config.total_steps)
        self.buffer = {
            "x": np.zeros((capacity, in_dim), np.float32),
            "a": np.zeros((capacity, act_dim), np.float32),
            "r": np.zeros((capacity, 1), np.float32),
            "x2": np.zeros((capacity, in_dim), np.float32),
            "done": np.zeros((capacity, 1), np.float32),
        }
        self.size = self.pos = 0
        self.step = 0  # environment steps so far
        self.updates = 0
        self.update_debt = 0.0  # fractional updates owed when updates_per_step * num_envs is not whole
        self.start_time = time.time()
        self.recent_returns: list[float] = []

    # ---- replay -------------------------------------------------------------------------------
    def _store(self, x, a, r, x2, done) -> None:
        n = len(x)
        idx = (self.pos + np.arange(n)) % len(self.buffer["x"])
        for key, value in (("x", x), ("a", a), ("r", r[:, None]), ("x2", x2), ("done", done[:, None])):
            self.buffer[key][idx] = value
        self.pos = int((self.pos + n) % len(self.buffer["x"]))
        self.size = min(self.size + n, len(self.buffer["x"]))

    def _sample(self):
        idx = self.rng.integers(0, self.size, size=self.cfg.batch_size)
        return [torch.from_numpy(self.buffer[k][idx]) for k in ("x", "a", "r", "x2", "done")]

    # ---- one gradient update ------------------------------------------------------------------
    def _update(self) -> dict[str, float]:
        x, a, r, x2, done = self._sample()
        alpha = self.log_alpha.exp().detach()
        with torch.no_grad():
            a2, logp2, _ = self.actor.sample(x2)
            q_next = torch.min(self.q1_target(x2, a2), self.q2_target(x2, a2)) - alpha * logp2
            target = r + self.cfg.gamma * (1 - done) * q_next
        critic_loss = F.mse_loss(self.q1(x, a), target) + F.mse_loss(self.q2(x, a), target)
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()
        stats = {"critic_loss": critic_loss.item()}

        self.updates += 1
        if self.updates % self.cfg.actor_every == 0:
            pi, logp, _ = self.actor.sample(x)
            actor_loss = (alpha * logp - torch.min(self.q1(x, pi), self.q2(x, pi))).mean()
            self.actor_opt.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor_opt.step()
            alpha_loss = -(self.log_alpha.exp() * (logp.detach() + self.target_entropy)).mean()
            self.alpha_opt.zero_grad(set_to_none=True)
            alpha_loss.backward()
            self.alpha_opt.step()
            stats["actor_loss"] = actor_loss.item()

        with torch.no_grad():  # Polyak-average the target critics
            for net, target_net in ((self.q1, self.q1_target), (self.q2, self.q2_target)):
                for p, tp in zip(net.parameters(), target_net.parameters()):
                    tp.lerp_(p, self.cfg.tau)
        return stats

    # ---- the loop -----------------------------------------------------------------------------
    def train(self) -> None:
        cfg = self.cfg
        (self.out / "checkpoints").mkdir(parents=True, exist_ok=True)
        (self.out / "config.json").write_text(json.dumps(asdict(cfg), indent=2))
        last = {}
        next_eval = (self.step // cfg.eval_every + 1) * cfg.eval_every
        while self.step < cfg.total_steps:
            feats = self.envs.features()  # the task of this transition, before episodes restart
            x = np.concatenate([self.envs.obs, feats], -1).astype(np.float32)
            if self.step < cfg.learning_starts:
                actions = self.rng.uniform(-1, 1, size=(cfg.num_envs, self.spec.act_dim)).astype(np.float32)
            else:
                with torch.no_grad():
                    actions = self.actor.sample(torch.from_numpy(x))[0].numpy()
            next_obs, rewards, terminals, finished = self.envs.step(actions)
            x2 = np.concatenate([next_obs, feats], -1).astype(np.float32)
            self._store(x, actions, rewards.astype(np.float32), x2, terminals.astype(np.float32))
            self.recent_returns = (self.recent_returns + finished)[-50:]
            self.step += cfg.num_envs

            if self.step >= cfg.learning_starts:
                self.update_debt += cfg.num_envs * cfg.updates_per_step
                while self.update_debt >= 1:
                    last = self._update()
                    self.update_debt -= 1
            if self.step >= next_eval or self.step >= cfg.total_steps:
                self._checkpoint(last)
                next_eval += cfg.eval_every

    def _checkpoint(self, last: dict[str, float]) -> None:
        returns = evaluate(self.actor, self.cfg.family, self.cfg.eval_episodes, seed=10_000 + self.step)
        means = {str(t): float(np.mean(r)) for t, r in returns.items()}
        record = {
            "step": self.step,
            "updates": self.updates,
            "seconds": round(time.time() - self.start_time, 1),
            "eval_mean_return": float(np.mean(list(means.values()))),
            "eval_return_per_task": means,
            "train_recent_return": float(np.mean(self.recent_returns)) if self.recent_returns else None,
            "alpha": self.log_alpha.exp().item(),
            **last,
        }
        save_actor(self.actor, self.out / "checkpoints" / f"step_{self.step:08d}.safetensors", {"step": str(self.step)})
        self._save_resume()  # first: a crash before the log line costs the line, which resume rewrites
        with open(self.out / "log.jsonl", "a") as log:
            log.write(json.dumps(record) + "\n")
        print(
            f"[{self.cfg.family}] step {self.step:>8}  eval {record['eval_mean_return']:9.1f}  "
            f"train {record['train_recent_return'] or float('nan'):9.1f}  alpha {record['alpha']:.3f}  "
            f"{record['seconds']:.0f}s",
            flush=True,
        )

    # ---- resume -------------------------------------------------------------------------------
    def _save_resume(self) -> None:
        state = {
            "config": asdict(self.cfg),
            "nets": {k: getattr(self, k).state_dict() for k in ("actor", "q1", "q2", "q1_target", "q2_target")},
            "opts": {k: getattr(self, k).state_dict() for k in ("actor_opt", "critic_opt", "alpha_opt")},
            "log_alpha": self.log_alpha.detach().clone(),
            "buffer": {k: v[: self.size] for k, v in self.buffer.items()},
            "counters": {"size": self.size, "pos": self.pos, "step": self.step, "updates": self.updates,
                         "update_debt": self.update_debt, "episodes": self.envs._episodes},
            "rng": self.rng.bit_generator.state,
            "torch_rng": torch.get_rng_state(),
            "recent_returns": self.recent_returns,
            "elapsed": time.time() - self.start_time,
        }
        with atomic_path(self.out / "resume.pt") as tmp:
            torch.save(state, tmp)

    def load_resume(self) -> None:
        state = torch.load(self.out / "resume.pt", weights_only=False)
        saved, now = state["config"], asdict(self.cfg)
        changed = sorted(k for k in saved.keys() | now.keys() if k != "threads" and saved.get(k) != now.get(k))
        if changed:  # threads may change: it does not change the run
            raise ValueError(f"resume.pt in {self.out} was written with other settings ({', '.join(changed)})")
        for k, sd in state["nets"].items():
            getattr(self, k).load_state_dict(sd)
        for k, sd in state["opts"].items():
            getattr(self, k).load_state_dict(sd)
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        c = state["counters"]
        for k, v in state["buffer"].items():
            self.buffer[k][: c["size"]] = v
        self.size, self.pos, self.step, self.updates = c["size"], c["pos"], c["step"], c["updates"]
        self.update_debt = c.get("update_debt", 0.0)
        self.envs._episodes = c.get("episodes", self.envs._episodes)  # fresh reset seeds, not the first ones again
        self._truncate_log()
        self.rng.bit_generator.state = state["rng"]
        torch.set_rng_state(state["torch_rng"])
        self.recent_returns = state["recent_returns"]
        self.start_time = time.time() - state["elapsed"]


    def _truncate_log(self) -> None:
        """Drop log lines past the resumed step (written after the last resume.pt)."""
        log = self.out / "log.jsonl"
        if log.exists():
            lines = [line for line in log.read_text().splitlines() if line and json.loads(line)["step"] <= self.step]
            write_text_atomic(log, "".join(line + "\n" for line in lines))


def train(config: SACConfig, out: str | Path, resume: bool = False) -> Path:
    trainer = SACTrainer(config, Path(out))
    if resume and (Path(out) / "resume.pt").exists():
        trainer.load_resume()
        print(f"[{config.family}] resumed at step {trainer.step}", flush=True)
    elif resume:
        raise ValueError(f"--resume given, but {out} holds no resume.pt to continue from")
    elif (Path(out) / "log.jsonl").exists():
        raise ValueError(f"{out} already holds a run; pass --resume to continue it or choose another --out")
    trainer.train()
    return Path(out)
