"""Speed of TG-DT on this machine, written as JSON: training steps/s and one full zero-shot evaluation.

    python bench/bench_tgdt.py --ckpt runs/.../last.ckpt --out bench/results/cheetah_vel_cpu.json

Measures, on Cheetah-vel medium data with the checkpoint's own hyperparameters:
- training steps/s of TG-DT (all three losses) and of its text-off control, on the batches of the
  default config (conf/cheetah_vel.yaml), after a few warm-up steps;
- training steps/s of Hugging Face ``transformers.DecisionTransformerModel`` of the same width,
  depth and heads (return-to-go, state, action tokens, no text) on the same batches;
- one full zero-shot evaluation (5 test tasks x 50 episodes) through ``tgdt.evaluation.evaluate``:
  all 250 episodes in one vector env with one batched model call per step;
- the same model in a per-episode, unbatched loop (one env, one episode at a time). It is measured
  on ``--unbatched-episodes`` episodes (one per task by default) and its time per episode given;
  ``unbatched_estimate_s`` scales that to 250 episodes, and says so.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import torch


def training_rate(step, batches, warmup: int = 3) -> float:
    for b in batches[:warmup]:
        step(b)
    start = time.perf_counter()
    for b in batches[warmup:]:
        step(b)
    return (len(batches) - warmup) / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ckpt", required=True, help="a TG-DT checkpoint of cheetah_vel (its hyperparameters are used)")
    parser.add_argument("--out", required=True, help="JSON file to write")
    parser.add_argument("--steps", type=int, default=23, help="training steps timed per model (after 3 warm-up steps)")
    parser.add_argument("--batch-size", type=int, default=16, help="segments per batch (conf/cheetah_vel.yaml: 16)")
    parser.add_argument("--segments-per-trajectory", type=int, default=2, help="as conf/cheetah_vel.yaml")
    parser.add_argument("--episodes", type=int, default=50, help="zero-shot episodes per test task")
    parser.add_argument("--unbatched-episodes", type=int, default=5, help="episodes run one at a time, spread over tasks")
    parser.add_argument("--threads", type=int, default=torch.get_num_threads(), help="torch threads")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)

    from transformers import DecisionTransformerConfig, DecisionTransformerModel

    from tgdt.data.datamodule import CheetahVelDataModule
    from tgdt.evaluation import evaluate, zero_shot_tasks
    from tgdt.model.lightning import TGDTModule
    from tgdt.policy import TGDTPolicy
    from tgdt.tasks import TaskStats, load_suite

    module = TGDTModule.load_from_checkpoint(args.ckpt, map_location="cpu")
    hp = module.hparams
    data = CheetahVelDataModule(quality="medium", batch_size=args.batch_size, collect_missing=False,
                                segments_per_trajectory=args.segments_per_trajectory, context_length=hp.context_length)
    data.setup("fit")
    loader = iter(data.train_dataloader())
    batches = [next(loader) for _ in range(args.steps + 3)]
    module.text_encoder.precompute([t for b in batches for t in b["description"] + b["same_task_negative"]])
    result = {
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpu_count": os.cpu_count(), "torch_threads": args.threads, "torch": torch.__version__},
        "checkpoint": args.ckpt,
        "batch_size": args.batch_size,
        "segments_per_trajectory": args.segments_per_trajectory,
        "context_length": hp.context_length,
        "training_steps_per_s": {},
    }

    def tgdt_step(text: bool):
        module.train()
        module.hparams.text = text
        module.use_tbc = module.use_tbm = text
        optimizer = torch.optim.AdamW([p for p in module.parameters() if p.requires_grad], lr=1e-4)

        def step(batch):
            loss = module.model_step(batch)["loss"]
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()

        return step

    result["training_steps_per_s"]["tgdt_full"] = training_rate(tgdt_step(True), batches)
    result["training_steps_per_s"]["tgdt_text_off"] = training_rate(tgdt_step(False), batches)
    # the timed steps trained and toggled the module: evaluate the checkpoint as it was saved
    module = TGDTModule.load_from_checkpoint(args.ckpt, map_location="cpu")

    config = DecisionTransformerConfig(state_dim=module.model.cfg.state_dim, act_dim=module.model.cfg.act_dim,
                                       hidden_size=hp.width, n_layer=hp.layers, n_head=hp.heads, n_inner=4 * hp.width,
                                       max_ep_len=1024, resid_pdrop=hp.dropout, embd_pdrop=hp.dropout,
                                       attn_pdrop=hp.attention_dropout)
    hf = DecisionTransformerModel(config)
    hf_optimizer = torch.optim.AdamW(hf.parameters(), lr=1e-4)

    def hf_step(batch):
        out = hf(states=batch["states"], actions=batch["actions"], returns_to_go=batch["returns_to_go"],
                 timesteps=batch["timesteps"], attention_mask=batch["mask"].long())
        m = batch["mask"]
        loss = ((out.action_preds - batch["actions"]) ** 2).mean(-1)[m].mean()
        hf_optimizer.zero_grad()
        loss.backward()
        hf_optimizer.step()

    result["training_steps_per_s"]["hf_decision_transformer"] = training_rate(hf_step, batches)
    result["evaluated_model"] = "text-off control" if not module.hparams.text else "TG-DT (text)"
    result["hf_decision_transformer"] = {"hidden_size": hp.width, "n_layer": hp.layers, "n_head": hp.heads,
                                         "parameters": sum(p.numel() for p in hf.parameters())}

    suite = load_suite("cheetah_vel")
    stats = {int(t): TaskStats(**s) for t, s in module.evaluation_context["train_stats"].items()}
    tasks = zero_shot_tasks(suite, stats)
    start = time.perf_counter()
    batched = evaluate(lambda texts, targets: TGDTPolicy(module, texts, targets), suite, tasks, args.episodes)
    batched_s = time.perf_counter() - start

    # the same model, one environment and one episode at a time
    start = time.perf_counter()
    unbatched_returns = []
    for i in range(args.unbatched_episodes):
        task = tasks[i % len(tasks)]
        policy = TGDTPolicy(module, task.description, task.target_return)
        env = suite.make_env(task.task)
        obs, _ = env.reset(seed=i)
        reward, total, done = None, 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy.act(obs, reward))
            total += reward
            done = terminated or truncated
        unbatched_returns.append(total)
    per_episode = (time.perf_counter() - start) / args.unbatched_episodes
    n = len(tasks) * args.episodes
    result["zero_shot_evaluation"] = {
        "tasks": len(tasks),
        "episodes_per_task": args.episodes,
        "batched_s": batched_s,
        "batched_mean_return": batched["mean_return"],
        "unbatched_episodes_measured": args.unbatched_episodes,
        "unbatched_s_per_episode": per_episode,
        "unbatched_estimate_s": per_episode * n,
        "unbatched_estimate_note": f"per-episode time measured on {args.unbatched_episodes} episodes, times {n}",
        "speedup": per_episode * n / batched_s,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
