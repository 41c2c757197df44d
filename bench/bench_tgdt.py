"""Speed of TG-DT on this machine, written as JSON: training steps/s and one full zero-shot evaluation.

    python bench/bench_tgdt.py --out bench/results/cheetah_vel_cpu.json --reference f003ee2 --reference 821a4a9

Every figure comes from this one run, each measurement in a fresh process (its own threads and
peak memory), on Cheetah-vel medium data with conf/cheetah_vel.yaml's model and batch:
- training steps/s of TG-DT (TBC + TBM + DT) in fp32 and under bf16 autocast (``bf16-mixed``), of
  its text-off control, and of Hugging Face ``transformers.DecisionTransformerModel`` of the same
  width, depth and heads on the same batches, after a few warm-up steps;
- one zero-shot evaluation (5 test tasks x 50 episodes, 200 steps each) through
  ``TGDTModule.zero_shot``: every episode in one vector env, one batched model call per step (in
  chunks of ``TGDTPolicy.chunk_size`` environments), in fp32 and in bf16; and the reference code's
  way, one episode at a time with the whole window recomputed every step, measured on
  ``--unbatched-episodes`` episodes and scaled to 250 (said so);
- with ``--reference REV`` (repeatable): the same training step and batched evaluation of the code at
  git revision REV, from a temporary worktree, e.g. the implementation an issue was measured on.
Models are freshly initialised (seed 0): the time of a step or a 200-step episode does not depend on
the weights. Peak resident memory is each measuring process's own (data, text cache and model included).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MODEL = {"width": 128, "layers": 3, "heads": 1, "dropout": 0.1, "attention_dropout": 0.0, "tbm_anchors": 8, "lr": 5e-4,
         "warmup_steps": 100}
DATA = {"quality": "medium", "batch_size": 16, "segments_per_trajectory": 2, "context_length": 20}


# ---- measurements, each run in its own process (``--worker``) ---------------------------------
def _setup(threads: int, steps: int = 0):
    import torch

    torch.set_num_threads(threads)
    torch.manual_seed(0)
    from tgdt.data.datamodule import CheetahVelDataModule
    from tgdt.model.lightning import TGDTModule

    data = CheetahVelDataModule(collect_missing=False, **DATA)
    data.setup("fit")
    module = TGDTModule(state_dim=17, act_dim=6, context_length=DATA["context_length"], **MODEL)
    module.evaluation_context = data.evaluation_context()
    loader = iter(data.train_dataloader())
    batches = [next(loader) for _ in range(steps)]
    if batches:
        module.text_encoder.precompute([t for b in batches for t in b["description"] + b["same_task_negative"]])
    return module, batches


def _rate(step, batches, warmup: int = 3) -> float:
    for b in batches[:warmup]:
        step(b)
    start = time.perf_counter()
    for b in batches[warmup:]:
        step(b)
    return (len(batches) - warmup) / (time.perf_counter() - start)


def measure_training(threads: int, steps: int, variants: list[str]) -> dict:
    import torch

    module, batches = _setup(threads, steps + 3)
    out = {}
    for variant in variants:
        if variant == "hf_decision_transformer_fp32":
            out[variant] = _hf_rate(module, batches)
            continue
        text = not variant.startswith("tgdt_text_off")
        module.train()
        module.hparams.text = text
        module.use_tbc = module.use_tbm = text
        optimizer = torch.optim.AdamW([p for p in module.parameters() if p.requires_grad], lr=1e-4)
        bf16 = variant.endswith("bf16")

        def step(batch, optimizer=optimizer, bf16=bf16):
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                loss = module.model_step(batch)["loss"]
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()

        out[variant] = _rate(step, batches)
    return {"training_steps_per_s": out}


def _hf_rate(module, batches) -> float:
    import torch
    from transformers import DecisionTransformerConfig, DecisionTransformerModel

    hp = module.hparams
    config = DecisionTransformerConfig(state_dim=17, act_dim=6, hidden_size=hp.width, n_layer=hp.layers, n_head=hp.heads,
                                       n_inner=4 * hp.width, max_ep_len=1024, resid_pdrop=hp.dropout,
                                       embd_pdrop=hp.dropout, attn_pdrop=hp.attention_dropout)
    hf = DecisionTransformerModel(config)
    optimizer = torch.optim.AdamW(hf.parameters(), lr=1e-4)

    def step(batch):
        out = hf(states=batch["states"], actions=batch["actions"], returns_to_go=batch["returns_to_go"],
                 timesteps=batch["timesteps"], attention_mask=batch["mask"].long())
        loss = ((out.action_preds - batch["actions"]) ** 2).mean(-1)[batch["mask"]].mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    return _rate(step, batches)


def measure_evaluation(threads: int, episodes: int, bf16: bool) -> dict:
    module, _ = _setup(threads)
    module.eval()
    _warm_up_imports()
    module.hparams.eval_precision = "bf16" if bf16 else "32"  # zero_shot's own autocast (an outer one it would switch off)
    start = time.perf_counter()
    result = module.zero_shot(episodes=episodes)
    seconds = time.perf_counter() - start
    from tgdt.policy import TGDTPolicy

    return {"batched_s": seconds, "tasks": len(result["tasks"]), "episodes_per_task": episodes,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "chunk_size": getattr(TGDTPolicy, "chunk_size", None)}  # None: a revision that decodes in one call


def _warm_up_imports() -> None:
    """Import and build one environment, so that the timed evaluation does not pay for imports."""
    from tgdt.tasks import load_suite

    load_suite("cheetah_vel").make_env(0).reset(seed=0)


def measure_unbatched(threads: int, episodes: int) -> dict:
    """One environment, one episode at a time, the whole window recomputed each step (the reference code's loop)."""
    import torch

    from tgdt.evaluation import zero_shot_tasks
    from tgdt.policy import TGDTPolicy
    from tgdt.tasks import TaskStats, load_suite

    module, _ = _setup(threads)
    module.eval()
    suite = load_suite("cheetah_vel")
    stats = {int(t): TaskStats(**s) for t, s in module.evaluation_context["train_stats"].items()}
    tasks = zero_shot_tasks(suite, stats)
    start = None
    for i in range(-1, episodes):  # episode -1 warms up (imports, text encoding) and is not timed
        if i == 0:
            start = time.perf_counter()
        task = tasks[i % len(tasks)]
        policy = TGDTPolicy(module, task.description, task.target_return)
        env = suite.make_env(task.task)
        obs, _ = env.reset(seed=i if i >= 0 else 10_000)
        reward, done = None, False
        with torch.no_grad():
            while not done:
                obs, reward, terminated, truncated, _ = env.step(policy.act(obs, reward))
                done = terminated or truncated
    return {"s_per_episode": (time.perf_counter() - start) / episodes, "episodes_measured": episodes}


def worker(args) -> None:
    if args.tree:  # import tgdt from a worktree of another revision, not from the installed checkout
        sys.meta_path = [f for f in sys.meta_path if "editable" not in repr(f).lower()]
        sys.path.insert(0, args.tree)
    import tgdt

    what = json.loads(args.worker)
    kind = what.pop("kind")
    result = {"training": measure_training, "evaluation": measure_evaluation, "unbatched": measure_unbatched}[kind](**what)
    result["tgdt_imported_from"] = str(Path(tgdt.__file__).parent.parent)
    print("BENCH-RESULT " + json.dumps(result), flush=True)


def run_worker(tree: str | None, **what) -> dict:
    command = [sys.executable, __file__, "--worker", json.dumps(what), "--out", "-"] + (["--tree", tree] if tree else [])
    env = {**os.environ, "OMP_NUM_THREADS": str(what.get("threads", 1))}
    done = subprocess.run(command, capture_output=True, text=True, env=env, check=False, cwd=tempfile.gettempdir() if tree else REPO)
    lines = [line for line in done.stdout.splitlines() if line.startswith("BENCH-RESULT ")]
    if done.returncode or not lines:
        raise SystemExit(f"bench worker {what} ({tree or 'this checkout'}) failed:\n{done.stderr[-2000:]}")
    print(f"  {what['kind']} ({tree or 'this checkout'}): done", file=sys.stderr, flush=True)
    return json.loads(lines[-1][len("BENCH-RESULT "):])


def worktree(rev: str, root: Path) -> str:
    path = root / rev
    subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-f", str(path), rev], check=True,
                   capture_output=True)
    return str(path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="JSON file to write")
    parser.add_argument("--steps", type=int, default=23, help="training steps timed per variant (after 3 warm-up steps)")
    parser.add_argument("--train-threads", type=int, default=1, help="torch threads of the training measurements")
    parser.add_argument("--eval-threads", type=int, default=2, help="torch threads of the evaluation measurements")
    parser.add_argument("--episodes", type=int, default=50, help="zero-shot episodes per test task")
    parser.add_argument("--unbatched-episodes", type=int, default=5, help="episodes of the one-at-a-time loop")
    parser.add_argument("--reference", action="append", default=[], help="a git revision to measure too (repeatable)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--tree", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        return worker(args)

    import torch

    from tgdt.utils.machine import cpu

    variants = ["tgdt_full_fp32", "tgdt_full_bf16", "tgdt_text_off_fp32", "hf_decision_transformer_fp32"]
    result = {
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
                    "cpu_count": os.cpu_count(), "torch": torch.__version__, "cpu": cpu(),
                    "load_average_1min_at_start": os.getloadavg()[0]},  # ~0: nothing else was running
        "revision": subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                                   text=True, check=False).stdout.strip(),
        "data": DATA, "model": MODEL, "train_threads": args.train_threads, "eval_threads": args.eval_threads,
    }
    train = run_worker(None, kind="training", threads=args.train_threads, steps=args.steps, variants=variants)
    result["training_steps_per_s"] = train["training_steps_per_s"]
    evaluation = {"tasks": 5, "episodes_per_task": args.episodes}
    for precision in ("fp32", "bf16"):
        e = run_worker(None, kind="evaluation", threads=args.eval_threads, episodes=args.episodes, bf16=precision == "bf16")
        evaluation[f"batched_s_{precision}"] = e["batched_s"]
        evaluation[f"peak_rss_mb_{precision}"] = e["peak_rss_mb"]
        evaluation["chunk_size"] = e["chunk_size"]
    result["zero_shot_evaluation"] = evaluation
    with tempfile.TemporaryDirectory() as root:
        references = {}
        try:
            for rev in args.reference:
                tree = worktree(rev, Path(root))
                ref = run_worker(tree, kind="training", threads=args.train_threads, steps=args.steps, variants=["tgdt_full_fp32"])
                e = run_worker(tree, kind="evaluation", threads=args.eval_threads, episodes=args.episodes, bf16=False)
                ref["zero_shot_batched_s_fp32"] = e["batched_s"]
                references[rev] = ref
            if args.reference:  # the one-at-a-time loop of the oldest reference: the plain implementation
                u = run_worker(str(Path(root) / args.reference[0]), kind="unbatched", threads=args.eval_threads,
                               episodes=args.unbatched_episodes)
                n = 5 * args.episodes
                evaluation["unbatched_full_recompute"] = {
                    "revision": args.reference[0], "s_per_episode": u["s_per_episode"],
                    "episodes_measured": u["episodes_measured"], "estimate_s": u["s_per_episode"] * n,
                    "note": f"per-episode time measured on {u['episodes_measured']} episodes, times {n}",
                }
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "prune"], capture_output=True, check=False)
        result["reference"] = references
    speedup = {}
    for rev, ref in references.items():
        base = ref["training_steps_per_s"]["tgdt_full_fp32"]
        speedup[f"training_fp32_vs_{rev}"] = result["training_steps_per_s"]["tgdt_full_fp32"] / base
        speedup[f"training_bf16_vs_{rev}"] = result["training_steps_per_s"]["tgdt_full_bf16"] / base
        speedup[f"evaluation_fp32_vs_{rev}"] = ref["zero_shot_batched_s_fp32"] / evaluation["batched_s_fp32"]
        speedup[f"evaluation_bf16_vs_{rev}"] = ref["zero_shot_batched_s_fp32"] / evaluation["batched_s_bf16"]
    if "unbatched_full_recompute" in evaluation:
        speedup["evaluation_fp32_vs_unbatched"] = evaluation["unbatched_full_recompute"]["estimate_s"] / evaluation["batched_s_fp32"]
    result["speedup"] = speedup
    from tgdt.evaluation import write_result

    write_result(result, args.out)  # atomically
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
