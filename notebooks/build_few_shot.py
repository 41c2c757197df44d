"""Write notebooks/few_shot.ipynb from the cells below, then execute it (outputs committed).

    python notebooks/build_few_shot.py            # the full notebook (about 2 minutes on 2 cores)
    TGDT_NOTEBOOK_QUICK=1 python notebooks/build_few_shot.py --no-write   # CI's shrunken run

tests/test_notebook.py executes the committed notebook itself with TGDT_NOTEBOOK_QUICK=1.
"""

from __future__ import annotations

import argparse
from pathlib import Path

HERE = Path(__file__).resolve().parent

CELLS = [
    ("md", """# Few-shot fine-tuning of a pretrained TG-DT

This notebook loads a **pretrained TG-DT** for Cheetah-vel from the zoo, lets it act zero-shot on a
test task it never saw (a running speed it is only *told* about), fine-tunes its decoder on a few
demonstrations of that task with the `FewShotFinetune` callback, and compares the two.

Everything runs on a CPU in a couple of minutes. Set `TGDT_NOTEBOOK_QUICK=1` to shrink it further
(CI does)."""),
    ("code", """import os

QUICK = os.environ.get("TGDT_NOTEBOOK_QUICK", "0") == "1"
MODEL = "cheetah_vel-medium"      # tgdt zoo list
TASK = 23                         # a Cheetah-vel test task (held out of training)
EPISODES = 5 if QUICK else 20     # evaluation episodes, before and after
DEMONSTRATIONS = 5                # test-task trajectories to fine-tune on
STEPS = 30 if QUICK else 200      # fine-tuning optimiser steps
LR = 1e-4"""),
    ("md", """## 1. A pretrained model from the zoo

`TGDTModule.from_pretrained` resolves a zoo name through the zoo folder, the local Hugging Face
cache, then the Hub, checking every file's sha256; the folder is `config.json` (model config and
the statistics acting needs) + `model.safetensors` + a model card."""),
    ("code", """import torch
from tgdt import zoo
from tgdt.model.lightning import TGDTModule

torch.manual_seed(0)
module = TGDTModule.from_pretrained(MODEL)
card = zoo.model_entry(MODEL)["zero_shot"]
print(f"{MODEL}: zero-shot {card['mean']:.1f} +- {card['std']:.1f} over seeds {card['seeds']} (its card)")
[task] = module.zero_shot_tasks([TASK])
print(f"test task {TASK}, target return {task.target_return:.1f}:\\n{task.description}")"""),
    ("md", """## 2. Zero-shot: the description alone

The same batched evaluation as `tgdt test`: every episode at once, the policy reading only the
task's description (its numbers inferred from the *training* tasks)."""),
    ("code", """import numpy as np
from tgdt.policy import TGDTPolicy

goal = module.evaluation_suite().parameters[TASK]   # the speed the description asks for (m/s)


def forward_velocity(model, seed=0):
    \"\"\"One episode of the model on TASK: its forward velocity at every step.\"\"\"
    policy = TGDTPolicy(model, task.description, task.target_return)
    env = model.evaluation_suite().make_env(TASK)
    obs, _ = env.reset(seed=seed)
    reward, done, velocity = None, False, []
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy.act(obs, reward))
        velocity.append(info["x_velocity"])
        done = terminated or truncated
    return np.array(velocity)


before = module.zero_shot([TASK], episodes=EPISODES)["tasks"][str(TASK)]
velocity_before = forward_velocity(module)
print(f"zero-shot: return {before['mean_return']:.1f} +- {before['std_return']:.1f}; "
      f"speed {velocity_before.mean():.2f} m/s against the goal's {goal} m/s")"""),
    ("md", """## 3. Few-shot fine-tuning with the callback

`FewShotFinetune` takes `DEMONSTRATIONS` trajectories of the test task (the data module's
`few_shot_episodes`, the only door to test-task data), freezes everything but the decoder, and
trains it with the DT loss alone, conditioned on the task's description. It changes the module it is
given, so it gets a copy. The datasets are made from the zoo's behaviour policies if missing (about
a minute, once). The same from the shell: `tgdt adapt --model zoo:cheetah_vel-medium --strategy
few-shot --episodes 5`."""),
    ("code", """import copy

import lightning as L
from tgdt.adaptation import FewShotFinetune
from tgdt.data.datamodule import CheetahVelDataModule

data = CheetahVelDataModule(quality=module.evaluation_context.get("quality", "medium"))
data.prepare_data()                      # collects the datasets if they are not on disk yet
adapted = copy.deepcopy(module)          # the pretrained weights stay as they are
trainer = L.Trainer(max_epochs=1, limit_val_batches=0, logger=False, enable_checkpointing=False,
                    enable_progress_bar=False, enable_model_summary=False,
                    callbacks=[FewShotFinetune(task=TASK, episodes=DEMONSTRATIONS, steps=STEPS, lr=LR)])
trainer.fit(adapted, datamodule=data)
print(f"{trainer.global_step} steps; trained: {adapted.finetuning['trained']}; "
      f"final DT loss {float(trainer.callback_metrics['train/loss_dt']):.4f}")"""),
    ("code", """after = adapted.zero_shot([TASK], episodes=EPISODES)["tasks"][str(TASK)]
velocity_after = forward_velocity(adapted)
print(f"few-shot:  return {after['mean_return']:.1f} +- {after['std_return']:.1f}; "
      f"speed {velocity_after.mean():.2f} m/s against the goal's {goal} m/s")"""),
    ("md", """## 4. Before and after"""),
    ("code", """import matplotlib.pyplot as plt

fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.5))
a.bar(["zero-shot", f"few-shot ({DEMONSTRATIONS} demos)"], [before["mean_return"], after["mean_return"]],
      yerr=[before["std_return"], after["std_return"]], capsize=4, color=["C0", "C1"])
a.set_ylabel(f"return ({EPISODES} episodes)")
a.set_title(f"Cheetah-vel test task {TASK}")
b.plot(velocity_before, label="zero-shot", color="C0")
b.plot(velocity_after, label="few-shot", color="C1")
b.axhline(goal, color="k", linestyle="--", label=f"goal {goal} m/s")
b.set_xlabel("step")
b.set_ylabel("forward velocity (m/s)")
b.legend()
fig.tight_layout()"""),
    ("md", """## 5. A short rollout

Frames come from MuJoCo's offscreen renderer when an OpenGL library is there: `MUJOCO_GL=egl`
(with `libegl1`) or `MUJOCO_GL=osmesa` (with `libosmesa6`) on a headless machine. Where none
loads, as on the CPU box this notebook was executed on, the cheetah is drawn from the simulator's
body positions instead (torso, thighs, shins, feet; x forward, z up)."""),
    ("code", """import mujoco

def rollout_frames(model, every=20, steps=120):
    policy = TGDTPolicy(model, task.description, task.target_return)
    try:
        env = model.evaluation_suite().make_env(TASK, render_mode="rgb_array", width=240, height=160)
        env.reset(seed=0)
        env.render()
        render = True
    except Exception as err:  # no OpenGL here: fall back to the body positions
        print(f"offscreen rendering unavailable ({type(err).__name__}); drawing body positions")
        env, render = model.evaluation_suite().make_env(TASK), False
    obs, _ = env.reset(seed=0)
    reward, frames = None, []
    for t in range(steps):
        obs, reward, *_ = env.step(policy.act(obs, reward))
        if t % every == 0:
            frames.append(env.render() if render else env.unwrapped.data.xpos[1:, [0, 2]].copy())
    return frames, render


frames, rendered = rollout_frames(adapted)
fig, axes = plt.subplots(1, len(frames), figsize=(2.2 * len(frames), 2.2))
chain = [[0, 1, 2, 3], [0, 4, 5, 6]]  # torso-bthigh-bshin-bfoot, torso-fthigh-fshin-ffoot
for ax, frame, t in zip(axes, frames, range(0, 10**6, 20)):
    if rendered:
        ax.imshow(frame)
    else:
        for leg in chain:
            ax.plot(frame[leg, 0], frame[leg, 1], "o-", color="C1")
        ax.set_xlim(frame[0, 0] - 1, frame[0, 0] + 1)
        ax.set_ylim(-0.2, 1.2)
        ax.set_aspect("equal")
    ax.set_title(f"t = {t}")
    ax.axis("off")
fig.tight_layout()"""),
]


def build():
    import nbformat

    nb = nbformat.v4.new_notebook()
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.cells = [nbformat.v4.new_markdown_cell(src) if kind == "md" else nbformat.v4.new_code_cell(src)
                for kind, src in CELLS]
    return nb


def execute(nb, timeout: int = 600):
    from nbclient import NotebookClient

    NotebookClient(nb, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(HERE)}}).execute()
    return nb


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--no-write", action="store_true", help="execute only (do not rewrite the committed notebook)")
    args = p.parse_args()
    import nbformat

    nb = execute(build())
    if not args.no_write:
        from tgdt.utils.io import write_text_atomic

        write_text_atomic(HERE / "few_shot.ipynb", nbformat.writes(nb))
        print(f"wrote {HERE / 'few_shot.ipynb'}")


if __name__ == "__main__":
    main()
