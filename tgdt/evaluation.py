"""Zero-shot evaluation: every test task from its description alone, all episodes rolled out at once.

The one evaluation path of tgdt (the validation loop during ``tgdt fit``, ``tgdt test``, the
benchmarks and, later, the baselines): a test task is given only as the description whose
statistics are inferred from the *training* tasks (:func:`tgdt.tasks.describe_test_task`), the
return-to-go starts at that description's expected return, and there is no test-task data and no
adaptation. ``episodes`` episodes of each task run side by side in one gymnasium vector env, with one
batched policy call per step.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Protocol, Sequence

import numpy as np

from tgdt.tasks import TaskStats, TaskSuite, describe_test_task
from tgdt.utils.memory import release_memory


@dataclass(frozen=True)
class ZeroShotTask:
    task: int
    description: str
    target_return: float  # the description's expected return: DT's initial return-to-go


class BatchedPolicy(Protocol):
    def reset(self) -> None: ...
    def act(self, observations: np.ndarray, rewards: np.ndarray | None = None) -> np.ndarray: ...


def zero_shot_tasks(
    suite: TaskSuite,
    train_stats: Mapping[int, TaskStats],
    tasks: Sequence[int] | None = None,
    target_returns: Mapping[int, float] | None = None,
) -> list[ZeroShotTask]:
    """The test tasks (or ``tasks``, which must be test tasks) with their training-inferred descriptions.

    ``target_returns`` gives, per *training* task, the return an episode should ask for; the test
    task's target is inferred from them as its other statistics are (``infer_task_stats``), and is
    both the description's "this trajectory's return" and the initial return-to-go. None: each
    training task's expected (expert mean) return, the one the description quotes as expected.
    """
    import dataclasses

    from tgdt.tasks import infer_task_stats
    from tgdt.tasks.descriptions import check_training_only

    tasks = list(suite.test_tasks if tasks is None else tasks)
    for t in tasks:
        if t not in suite.test_tasks:
            raise ValueError(f"task {t} is not a test task of {suite.name}; test tasks: {list(suite.test_tasks)}")
    if target_returns is not None:
        check_training_only(suite, target_returns)
        missing = sorted(set(train_stats) - set(target_returns))
        if missing:
            raise ValueError(f"no target return for training task(s) {missing} of {suite.name}")
        targets = {u: TaskStats(train_stats[u].episode_length, float(target_returns[u])) for u in train_stats}
    out = []
    for t in tasks:
        d = describe_test_task(suite, t, train_stats)
        if target_returns is not None:
            d = dataclasses.replace(d, trajectory_return=infer_task_stats(suite, t, targets).expected_return)
        out.append(ZeroShotTask(t, d.text, d.trajectory_return))
    return out


def evaluate(
    make_policy: Callable[[list[str], list[float]], BatchedPolicy],
    suite: TaskSuite,
    tasks: Sequence[ZeroShotTask],
    episodes: int = 50,
    seed: int = 0,
    progress: bool = False,
    max_envs: int | None = None,
) -> dict:
    """Roll out ``episodes`` episodes of every task at once; per-task and mean returns (and success).

    ``max_envs`` bounds the environments alive at once: the episodes then run in waves of at most
    that many (a Meta-World environment holds ~23 MB, so 250 of them ~5.9 GB). Episode i of the
    whole evaluation resets with ``seed + i`` whatever the waves, so the result does not depend on them.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be positive, got {episodes}")
    if max_envs is not None and max_envs < 1:
        raise ValueError(f"max_envs must be a positive number of environments or None, got {max_envs}")
    slots = [(t, e) for t in tasks for e in range(episodes)]
    wave = len(slots) if max_envs is None else max_envs
    waves = [_rollout(make_policy, suite, slots[start : start + wave], seed + start, progress)
             for start in range(0, len(slots), wave)]
    per_episode = {key: np.concatenate([w[key] for w in waves]) for key in waves[0]}
    return summarise(suite, tasks, episodes, seed, per_episode)


REFERENCE_POLICIES = ("random", "zero")  # policies that read nothing: the floors a model's return is read against


class ReferencePolicy:
    """A batched policy that reads neither text nor observation: uniform random actions in [-1, 1]
    (seeded) or zero actions (no joint torque; on Meta-World the arm holds still)."""

    def __init__(self, n: int, act_dim: int, kind: str = "random", seed: int = 0):
        if kind not in REFERENCE_POLICIES:
            raise ValueError(f"reference policy {kind!r} is unknown; one of {', '.join(REFERENCE_POLICIES)}")
        self.n, self.act_dim, self.kind, self.rng = n, act_dim, kind, np.random.default_rng(seed)

    def reset(self) -> None:
        pass

    def act(self, observations: np.ndarray, rewards: np.ndarray | None = None) -> np.ndarray:
        if self.kind == "zero":
            return np.zeros((self.n, self.act_dim), np.float32)
        return self.rng.uniform(-1, 1, size=(self.n, self.act_dim)).astype(np.float32)


def reference_return(suite: TaskSuite, tasks: Sequence[int], episodes: int = 50, seed: int = 0,
                     kind: str = "random", max_envs: int | None = None) -> dict:
    """:func:`evaluate` of a :class:`ReferencePolicy` on ``tasks`` (any task ids of ``suite``): the same
    episodes, seeds and metrics as a model's zero-shot evaluation, so the figures sit beside it."""
    if kind not in REFERENCE_POLICIES:
        raise ValueError(f"reference policy {kind!r} is unknown; one of {', '.join(REFERENCE_POLICIES)}")
    act_dim = suite.make_env(tasks[0]).action_space.shape[0]
    return evaluate(lambda texts, targets: ReferencePolicy(len(texts), act_dim, kind, seed), suite,
                    [ZeroShotTask(t, "", 0.0) for t in tasks], episodes, seed, max_envs=max_envs)


# What each family's episodes record besides the return: per-step info summed over the episode's
# steps (divided by its length: a mean per step), for the goal-following metrics (goal_metrics).
GOAL_INFO = {"cheetah_vel": ("x_velocity",), "cheetah_dir": ("x_velocity",), "ant_dir": ("x_velocity", "y_velocity")}


def _rollout(make_policy, suite: TaskSuite, slots, seed: int, progress: bool) -> dict[str, np.ndarray]:
    """Every (task, episode) of ``slots`` side by side in one vector env; slot i resets with ``seed + i``.

    Returns per-slot arrays: "return", "length", and "success" / "time_to_success" (Meta-World;
    NaN: never) or the mean of each of the family's ``GOAL_INFO`` quantities over the episode.
    """
    import gymnasium

    metaworld = suite.family == "metaworld"

    def factory(task: int, episode: int):
        # Meta-World: episode e of a task runs goal variation e % 50, as the datasets do
        return lambda: suite.make_env(task, **({"goal": episode % 50} if metaworld else {}))

    envs = gymnasium.vector.SyncVectorEnv(
        [factory(t.task, e) for t, e in slots], autoreset_mode=gymnasium.vector.AutoresetMode.SAME_STEP
    )
    policy = make_policy([t.description for t, _ in slots], [t.target_return for t, _ in slots])
    policy.reset()
    observations, _ = envs.reset(seed=[seed + i for i in range(len(slots))])
    n = len(slots)
    returns, lengths = np.zeros(n), np.zeros(n, dtype=int)
    success, first_success, alive = np.zeros(n), np.full(n, np.nan), np.ones(n, dtype=bool)
    sums = {key: np.zeros(n) for key in GOAL_INFO.get(suite.family, ())}
    rewards = None
    with _bar(progress, suite.episode_length, f"zero-shot {suite.name}: {n} episodes") as bar:
        while alive.any():
            actions = policy.act(observations, rewards)
            observations, rewards, terminated, truncated, info = envs.step(actions)
            done = terminated | truncated
            returns += np.where(alive, rewards, 0.0)
            lengths += alive
            if metaworld:
                succeeded = alive & (step_info(info, "success", done) > 0)
                first_success = np.where(succeeded & np.isnan(first_success), lengths, first_success)
                success = np.maximum(success, succeeded)
            for key in sums:
                sums[key] += np.where(alive, step_info(info, key, done), 0.0)
            alive &= ~done  # a finished env restarts (SAME_STEP); its new episode is not counted
            bar()
    envs.close()
    del envs, policy
    release_memory()  # free this wave's simulators before the next wave builds its own
    out = {"return": returns, "length": lengths}
    if metaworld:
        out.update(success=success, time_to_success=first_success)
    out.update({key: total / np.maximum(lengths, 1) for key, total in sums.items()})
    return out


def step_info(info: dict, key: str, done: np.ndarray) -> np.ndarray:
    """``info[key]`` of the step just taken, per sub-environment of a SAME_STEP-autoreset vector env.

    A sub-environment that finished on this step has already been reset: its step's info is in
    ``info["final_info"]`` and ``info`` holds its reset's info (which may lack ``key``). Missing
    entries read as 0.
    """
    value = np.zeros(len(done))
    if key in info:
        value = np.where(info.get("_" + key, True), info[key], value)
    final = info.get("final_info", {})
    if key in final:
        value = np.where(done & final.get("_" + key, done), final[key], value)
    return value.astype(float)


def summarise(suite, tasks, episodes, seed, per_episode: dict[str, np.ndarray]) -> dict:
    """The evaluation's JSON: per task its returns, length and goal-following, then :func:`aggregate`."""
    per_task = {}
    for i, t in enumerate(tasks):
        part = {key: values[i * episodes : (i + 1) * episodes] for key, values in per_episode.items()}
        r = part["return"]
        entry = {
            "description": t.description,
            "target_return": t.target_return,
            "mean_return": float(r.mean()),
            "std_return": float(r.std()),
            "mean_length": float(part["length"].mean()),
            "returns": [round(float(x), 3) for x in r],
        }
        if "success" in part:
            entry["success_rate"] = float(part["success"].mean())
        entry.update(goal_metrics(suite, t.task, part))
        per_task[str(t.task)] = entry
    return aggregate(suite, per_task, episodes, seed)


def goal_metrics(suite: TaskSuite, task: int, part: dict[str, np.ndarray]) -> dict:
    """What the agent achieved of what it was asked, per task (issue: goal-following metrics).

    Cheetah-vel: mean forward velocity (m/s) against the goal velocity; Cheetah-dir: mean signed
    velocity against the direction (+1 / -1); Ant-dir: the heading of the displacement (degrees)
    and its error to the goal angle, and the mean speed along the goal direction; Meta-World: the
    mean number of steps to the first success, over the episodes that succeed.
    """
    goal = suite.parameters[task]
    if suite.family == "cheetah_vel":
        v = part["x_velocity"]
        return {"goal_velocity": float(goal), "mean_velocity": float(v.mean()), "velocities": [round(float(x), 4) for x in v]}
    if suite.family == "cheetah_dir":
        v = part["x_velocity"]
        return {"goal_direction": float(goal), "mean_velocity": float(v.mean()),
                "direction_agreement": float(np.mean(np.sign(v) == np.sign(goal)))}
    if suite.family == "ant_dir":
        vx, vy = part["x_velocity"], part["y_velocity"]
        heading = np.arctan2(vy, vx)  # of the displacement: the mean velocity's direction
        error = np.abs((heading - goal + np.pi) % (2 * np.pi) - np.pi)
        mean_heading = np.arctan2(np.sin(heading).mean(), np.cos(heading).mean())
        return {"goal_angle_deg": float(np.degrees(goal)), "heading_deg": float(np.degrees(mean_heading) % 360),
                "heading_error_deg": float(np.degrees(error).mean()),
                "speed_along_goal": float((vx * np.cos(goal) + vy * np.sin(goal)).mean())}
    if "time_to_success" in part:
        t = part["time_to_success"]
        return {"mean_time_to_success": float(np.nanmean(t)) if np.isfinite(t).any() else None}
    return {}


def aggregate(suite: TaskSuite, per_task: dict[str, dict], episodes: int, seed: int) -> dict:
    """The result of per-task entries: mean return, success rate, requested vs achieved across tasks."""
    result = {
        "benchmark": suite.name,
        "episodes_per_task": episodes,
        "seed": seed,
        "mean_return": float(np.mean([v["mean_return"] for v in per_task.values()])),
        "tasks": per_task,
    }
    entries = list(per_task.values())
    if all("success_rate" in v for v in entries):
        result["success_rate"] = float(np.mean([v["success_rate"] for v in entries]))
    if all("goal_velocity" in v for v in entries):
        asked, got = np.array([v["goal_velocity"] for v in entries]), np.array([v["mean_velocity"] for v in entries])
        result["goal_following"] = {"requested": asked.tolist(), "achieved": got.round(4).tolist(),
                                    "mean_absolute_error": float(np.abs(got - asked).mean()),
                                    "correlation": float(np.corrcoef(asked, got)[0, 1]) if len(entries) > 1 and got.std() > 0 else None}
    elif all("goal_angle_deg" in v for v in entries):
        result["goal_following"] = {"requested_deg": [v["goal_angle_deg"] for v in entries],
                                    "achieved_deg": [round(v["heading_deg"], 2) for v in entries],
                                    "mean_heading_error_deg": float(np.mean([v["heading_error_deg"] for v in entries]))}
    elif all("goal_direction" in v for v in entries):
        result["goal_following"] = {"requested": [v["goal_direction"] for v in entries],
                                    "achieved": [round(v["mean_velocity"], 4) for v in entries],
                                    "direction_agreement": float(np.mean([v["direction_agreement"] for v in entries]))}
    return result


def write_result(result: dict, path: str | Path) -> Path:
    """Write ``result`` as JSON, atomically (a crash leaves the old file or none, never half of one)."""
    from tgdt.utils.io import atomic_path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(result, indent=2) + "\n")
    return path


def format_result(result: dict) -> str:
    """A short table: one line per task, then the mean."""
    lines = [f"zero-shot {result['benchmark']}, {result['episodes_per_task']} episodes per task (seed {result['seed']})"]
    for task, v in result["tasks"].items():
        extra = f"  success {v['success_rate']:.0%}" if "success_rate" in v else ""
        if "goal_velocity" in v:
            extra = f"  velocity {v['mean_velocity']:.2f} (goal {v['goal_velocity']:.2f})"
        elif "goal_angle_deg" in v:
            extra = f"  heading {v['heading_deg']:.0f} deg (goal {v['goal_angle_deg']:.0f})"
        elif "goal_direction" in v:
            extra = f"  velocity {v['mean_velocity']:.2f} (direction {v['goal_direction']:+.0f})"
        lines.append(f"  task {task:>3}: return {v['mean_return']:9.1f} +- {v['std_return']:7.1f}  (target {v['target_return']:.1f}){extra}")
    extra = f", success {result['success_rate']:.0%}" if "success_rate" in result else ""
    lines.append(f"  mean return {result['mean_return']:.1f}{extra}")
    return "\n".join(lines)


class _bar:
    """A rich progress bar over environment steps (or nothing)."""

    def __init__(self, enabled: bool, total: int, description: str):
        self.enabled, self.total, self.description = enabled, total, description

    def __enter__(self):
        if not self.enabled:
            return lambda: None
        from rich.progress import Progress

        self.progress = Progress(transient=True)
        self.progress.start()
        job = self.progress.add_task(self.description, total=self.total)
        return lambda: self.progress.advance(job)

    def __exit__(self, *exc):
        if self.enabled:
            self.progress.stop()
        return False
