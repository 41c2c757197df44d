"""The ``tgdt`` command line.

    tgdt tasks --benchmark cheetah_vel          # a benchmark's tasks, split and test descriptions
    tgdt tasks --benchmark ml10 --stats s.json  # test descriptions from measured training statistics
    tgdt tasks --benchmark ml10 --from-data expert   # ... or from the training tasks' datasets on disk
    tgdt fit --config conf/cheetah_vel.yaml     # train TG-DT (Lightning's CLI: fit, validate, test)
    tgdt test --ckpt_path last.ckpt             # zero-shot evaluation of a checkpoint on its own
    tgdt adapt --ckpt_path last.ckpt --strategy share --k 2        # data sharing, then zero-shot
    tgdt adapt --ckpt_path last.ckpt --strategy few-shot --episodes 5   # few-shot fine-tuning
    tgdt plot embeddings --ckpt_path last.ckpt --output fig.png   # the text-behaviour space (t-SNE)

Each subcommand imports what it needs when it runs, so ``tgdt --help`` stays fast.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence


LIGHTNING_COMMANDS = ("fit", "validate", "test")


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in LIGHTNING_COMMANDS and not _checkpoint_only_test(argv):
        import os

        from tgdt.lightning_cli import run

        try:
            run(argv)
        except (ValueError, FileNotFoundError) as err:  # bad option values: one line (TGDT_DEBUG=1: traceback)
            if os.environ.get("TGDT_DEBUG"):
                raise
            print(f"tgdt {argv[0]}: error: {_one_line(err)}", file=sys.stderr)
            return 2
        return 0
    parser = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return args.run(args) or 0
    except (ValueError, OSError) as err:  # bad input or a missing file: one clear line, no traceback
        print(f"tgdt {args.command}: error: {err}", file=sys.stderr)
        return 2


def _build_parser() -> argparse.ArgumentParser:
    from tgdt import __version__

    parser = argparse.ArgumentParser(prog="tgdt", description="Text-guided offline meta-RL (TG-DT).")
    parser.add_argument("--version", action="version", version=f"tgdt {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    tasks = commands.add_parser("tasks", help="list a benchmark's tasks, train/test split and test descriptions")
    tasks.add_argument("--benchmark", required=True, help="benchmark suite name, e.g. cheetah_vel (see tgdt.tasks)")
    tasks.add_argument(
        "--stats",
        metavar="FILE",
        help="JSON of training-task statistics ({'benchmark': ..., 'tasks': {'<id>': {'episode_length': ..., "
        "'expected_return': ...}}}) to fill the test descriptions; training tasks only",
    )
    tasks.add_argument(
        "--from-data",
        metavar="QUALITY",
        help="fill the test descriptions from the training tasks' datasets of this quality (e.g. expert)",
    )
    tasks.set_defaults(run=_run_tasks)

    commands.add_parser("fit", help="train TG-DT: tgdt fit --config conf/<benchmark>.yaml (see --help)", add_help=False)
    commands.add_parser("validate", help="zero-shot evaluation through Lightning's validate loop", add_help=False)
    test = commands.add_parser(
        "test", help="zero-shot evaluation of a checkpoint on its own (with --config: Lightning's test loop)"
    )
    _add_model_arguments(test)
    test.add_argument("--episodes", type=int, default=None, help="episodes per test task (default: the model's eval_episodes, 50)")
    test.add_argument("--tasks", type=int, nargs="+", default=None, help="test tasks to evaluate (default: all)")
    test.add_argument("--seed", type=int, default=0, help="episode i of the evaluation resets with seed + i")
    test.add_argument("--target", default=None, type=_target,
                      help="the return an episode asks for: expert_mean, data_mean, data_q75, data_q90, data_max, "
                           "or a number for every task (default: the model's zero_shot_target)")
    test.add_argument("--guidance", type=float, default=None,
                      help="TG-DT: classifier-free guidance weight of the actions (default: the model's guidance; "
                           "needs a model trained with text_dropout)")
    test.add_argument("--output", default=None, help="JSON file for the results (default: beside the checkpoint)")
    test.set_defaults(run=_run_test)

    adapt = commands.add_parser(
        "adapt", help="adapt a checkpoint to each test task (data sharing or few-shot), then evaluate each copy"
    )
    _add_model_arguments(adapt)
    adapt.add_argument("--strategy", required=True, choices=("share", "few-shot"),
                       help="share: the k training trajectories with the nearest descriptions (no test-task data); "
                       "few-shot: --episodes trajectories of the test task")
    adapt.add_argument("--k", type=int, default=2, help="share: training trajectories to fine-tune on (0: plain zero-shot)")
    adapt.add_argument("--retrieval", default="nearest", choices=("nearest", "random"),
                       help="share: the trajectories with the nearest descriptions (the paper's), or k drawn at random "
                       "(the control for the description's part)")
    adapt.add_argument("--episodes", type=int, default=5, help="few-shot: test-task trajectories to fine-tune on")
    adapt.add_argument("--rehearsal", type=float, default=0.0,
                       help="few-shot: share of the segments drawn from the training tasks' own data (0: the test "
                       "task's episodes alone, the paper's)")
    adapt.add_argument("--share", type=int, default=0,
                       help="few-shot: also fine-tune on the training trajectories with the nearest descriptions, as "
                       "--strategy share takes them (0: none, the paper's)")
    adapt.add_argument("--tune", default="decoder", choices=("decoder", "text"),
                       help="few-shot: what the episodes train: the decoder (the paper's), or one offset of the text "
                       "tokens, which the copy adds to every text it reads, with every weight frozen (prompt tuning)")
    adapt.add_argument("--steps", type=int, default=200, help="fine-tuning optimiser steps per test task")
    adapt.add_argument("--lr", type=float, default=1e-4, help="fine-tuning AdamW learning rate (constant)")
    adapt.add_argument("--batch-size", type=int, default=16, help="segments per fine-tuning step")
    adapt.add_argument("--seed", type=int, default=0, help="seed of the fine-tuning (segments, dropout)")
    adapt.add_argument("--target", default="model", choices=("model", "episodes_max", "episodes_mean"),
                       help="what an adapted copy asks for: the model's zero_shot_target, or the best / mean return "
                       "of the episodes it was fine-tuned on")
    adapt.add_argument("--quality", default=None, help="data the episodes come from (default: what the model trained on)")
    adapt.add_argument("--tasks", type=int, nargs="+", default=None, help="test tasks to adapt to (default: all)")
    adapt.add_argument("--eval-episodes", type=int, default=None, help="evaluation episodes per task (default: the model's, 50)")
    adapt.add_argument("--eval-seed", type=int, default=0, help="as tgdt test --seed: the same initial states as zero-shot")
    adapt.add_argument("--data-root", default=None, help="dataset root (default $TGDT_DATA or ~/.cache/tgdt/datasets)")
    adapt.add_argument("--output", default=None, help="JSON file for the results (default: beside the checkpoint)")
    adapt.set_defaults(run=_run_adapt)

    zoo = commands.add_parser("zoo", help="the pretrained TG-DT models: list, info, download, push")
    zoo_commands = zoo.add_subparsers(dest="zoo_command", metavar="ACTION", required=True)
    zoo_commands.add_parser("list", help="the registered models and their zero-shot figures").set_defaults(run=_run_zoo_list)
    for action, text in (("info", "a model's registry entry and card"),
                         ("download", "fetch a model's files (zoo folder, HF cache or Hub) and check their sha256")):
        cmd = zoo_commands.add_parser(action, help=text)
        cmd.add_argument("name", help="a zoo model, e.g. cheetah_vel-medium (tgdt zoo list)")
        cmd.set_defaults(run=_run_zoo_info if action == "info" else _run_zoo_download)
    push = zoo_commands.add_parser("push", help="upload a model's folder to a Hub repo (needs a token)")
    push.add_argument("name", help="a zoo model")
    push.add_argument("--repo-id", required=True, help="Hub repo to push to, e.g. you/tgdt-cheetah_vel-medium")
    push.add_argument("--private", action="store_true")
    push.set_defaults(run=_run_zoo_push)

    plot = commands.add_parser("plot", help="figures of a trained TG-DT")
    plot_commands = plot.add_subparsers(dest="plot_command", metavar="FIGURE", required=True)
    embeddings = plot_commands.add_parser(
        "embeddings", help="t-SNE of text and behaviour features by task, and matched / mismatched similarities")
    _add_model_arguments(embeddings)
    embeddings.add_argument("--output", default=None, help="the PNG to write (default: beside the checkpoint, .embeddings.png)")
    embeddings.add_argument("--segments", type=int, default=20, help="behaviour segments per training task")
    embeddings.add_argument("--seed", type=int, default=0, help="which segments are drawn, and t-SNE's seed")
    embeddings.set_defaults(run=_run_plot_embeddings)

    behaviour = commands.add_parser("behaviour", help="train the behaviour policies that collect the offline data")
    behaviour_commands = behaviour.add_subparsers(dest="behaviour_command", metavar="ACTION", required=True)
    train = behaviour_commands.add_parser("train", help="task-conditioned SAC over all tasks of a MuJoCo family")
    _add_dataclass_arguments(train, "tgdt.behaviour.config", "SACConfig")
    train.add_argument("--out", required=True, help="run folder: log.jsonl, checkpoints/, resume.pt")
    train.add_argument("--resume", action="store_true", help="continue the run in --out from its resume.pt")
    train.set_defaults(run=_run_behaviour_train)

    data = commands.add_parser("data", help="create and inspect the offline datasets")
    data_commands = data.add_subparsers(dest="data_command", metavar="ACTION", required=True)
    collect = data_commands.add_parser("collect", help="create a benchmark's datasets from the zoo's behaviour policies")
    collect.add_argument("--benchmark", required=True, help="benchmark suite, e.g. cheetah_vel")
    collect.add_argument("--quality", required=True, help="expert, medium or mixed")
    collect.add_argument("--seed", type=int, default=0, help="collection seed (same seed, same bytes)")
    collect.add_argument("--episodes", type=int, help="episodes per task (default 100 MuJoCo, 50 Meta-World)")
    collect.add_argument("--tasks", type=int, nargs="+", help="only these task ids (default: every task of the suite)")
    collect.add_argument("--force", action="store_true", help="re-create datasets that already exist")
    collect.add_argument("--root", help="data root (default $TGDT_DATA, $MINARI_DATASETS_PATH or ~/.cache/tgdt/datasets)")
    collect.set_defaults(run=_run_data_collect)
    info = data_commands.add_parser("info", help="list the datasets on disk")
    info.add_argument("--root", help="data root (default as for collect)")
    info.set_defaults(run=_run_data_info)
    return parser


def _run_data_collect(args: argparse.Namespace) -> int:
    import time

    from tgdt.data.collect import collect
    from tgdt.utils.io import check_folder

    root = check_folder(args.root, f"--root {args.root}") if args.root else None
    start = time.perf_counter()
    written = collect(args.benchmark, args.quality, seed=args.seed, episodes=args.episodes, tasks=args.tasks,
                      force=args.force, root=root)
    print(f"{len(written)} dataset(s) written in {time.perf_counter() - start:.1f} s")
    return 0


def _run_data_info(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from tgdt.data.store import data_root, list_datasets
    from tgdt.utils.io import check_folder

    root = check_folder(args.root, f"--root {args.root}") if args.root else data_root()
    table = Table(title=f"tgdt datasets under {root}")
    for column in ("family", "quality", "task", "episodes", "steps", "zoo registry"):
        table.add_column(column)
    for d in list_datasets(root):
        table.add_row(d["family"], d["quality"], str(d["task"]), str(d["episodes"]), str(d["steps"]), d["registry_version"])
    Console().print(table)
    return 0


def _one_line(err: Exception) -> str:
    """Our own message out of jsonargparse's report (it lists every class a value failed to build)."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    ours = [line[2:] for line in lines if line.startswith("- ") and "NoneType" not in line]
    return ours[0] if ours else lines[0]


def _checkpoint_only_test(argv: list[str]) -> bool:
    """``tgdt test`` without a config evaluates a checkpoint alone; with one, Lightning's test loop runs."""
    return argv[0] == "test" and not any(a == "--config" or a.startswith("--config=") for a in argv)


def _target(value: str):
    """--target: a zero-shot target's name, or a return (a number)."""
    from tgdt.model.checks import ZERO_SHOT_TARGETS

    if value in ZERO_SHOT_TARGETS:
        return value
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number or one of {', '.join(ZERO_SHOT_TARGETS)}, got {value!r}") from None
    if number != number or number in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be finite, got {value!r}")
    return number


def _add_model_arguments(parser: argparse.ArgumentParser) -> None:
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--ckpt_path", help="a TG-DT checkpoint (tgdt fit writes last.ckpt)")
    which.add_argument("--model", help="a pretrained model: zoo:NAME (tgdt zoo list), or a save_pretrained folder")
    parser.add_argument("--device", default="cpu", help="torch device to run the model on")  # read by _load_model


def _model_source(args: argparse.Namespace, suffix: str):
    """(what to load, the default output path) of --ckpt_path / --model."""
    from pathlib import Path

    if args.ckpt_path:
        ckpt = Path(args.ckpt_path)
        return str(ckpt), ckpt.with_name(ckpt.stem + suffix)
    name = args.model.removeprefix("zoo:")
    return args.model, Path(f"{Path(name).name}{suffix}")


def _load_model(args: argparse.Namespace):
    """The module of --ckpt_path (a Lightning checkpoint of TG-DT or a baseline) or --model (zoo:NAME,
    a pretrained folder or a Hub id)."""
    from tgdt.model.lightning import TGDTModule
    from tgdt.model.zero_shot import ZeroShotModule

    if args.ckpt_path:
        return ZeroShotModule.from_checkpoint(args.ckpt_path, device=args.device)
    name = args.model
    if name.startswith("zoo:"):
        from tgdt import zoo

        name = name.removeprefix("zoo:")
        zoo.model_entry(name)  # an unknown name: one line listing the zoo
    return TGDTModule.from_pretrained(name, map_location=args.device)


def _run_test(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tgdt.evaluation import format_result, write_result
    from tgdt.model.checks import check_evaluation_options
    from tgdt.utils.io import check_folder

    source, default_output = _model_source(args, ".zero_shot.json")
    check_evaluation_options(args.tasks, args.episodes, args.seed)  # before the checkpoint loads, not after
    output = Path(args.output) if args.output else default_output
    if output.is_dir():
        raise ValueError(f"--output {output} is a folder; give the path of a JSON file to write")
    check_folder(output.parent, f"the folder of --output {output}")
    module = _load_model(args)
    if args.guidance is not None:
        if not hasattr(module, "set_guidance"):
            raise ValueError(f"--guidance is an option of TG-DT models, not of {type(module).__name__}")
        module.set_guidance(args.guidance)
    result = module.zero_shot(tasks=args.tasks, episodes=args.episodes, seed=args.seed, progress=True, target=args.target)
    result["checkpoint" if args.ckpt_path else "model"] = source
    print(format_result(result))
    out = write_result(result, output)
    print(f"written to {out}")
    return 0


def _run_adapt(args: argparse.Namespace) -> int:
    from pathlib import Path

    from tgdt.adaptation import adapt
    from tgdt.evaluation import format_result, write_result
    from tgdt.model.checks import check_evaluation_options
    from tgdt.utils.io import check_folder

    source, default_output = _model_source(args, "")
    check_evaluation_options(args.tasks, args.eval_episodes, args.eval_seed)
    for name in ("k", "episodes", "steps", "batch_size"):
        value = getattr(args, name)
        if value < (0 if name == "k" else 1):
            raise ValueError(f"--{name.replace('_', '-')} must be {'>= 0' if name == 'k' else 'positive'}, got {value}")
    if not 0 < args.lr < 1:
        raise ValueError(f"--lr must be in (0, 1), got {args.lr}")
    if args.retrieval != "nearest" and args.strategy != "share":
        raise ValueError(f"--retrieval {args.retrieval} applies to --strategy share only, not {args.strategy}")
    if not 0 <= args.rehearsal < 1:
        raise ValueError(f"--rehearsal must be a share of the segments in [0, 1), got {args.rehearsal}")
    if args.rehearsal and args.strategy != "few-shot":
        raise ValueError(f"--rehearsal applies to --strategy few-shot only, not {args.strategy}")
    what = (f"k{args.k}" + ("_random" if args.retrieval == "random" else "")) if args.strategy == "share" else f"episodes{args.episodes}"
    if args.share < 0:
        raise ValueError(f"--share must be >= 0 training trajectories, got {args.share}")
    if args.share and args.strategy != "few-shot":
        raise ValueError(f"--share applies to --strategy few-shot only, not {args.strategy} (data sharing alone is --k)")
    what += f"_rehearsal{args.rehearsal:g}" if args.rehearsal else ""
    what += f"_share{args.share}" if args.share else ""
    if args.tune != "decoder" and args.strategy != "few-shot":
        raise ValueError(f"--tune {args.tune} applies to --strategy few-shot only, not {args.strategy}")
    if args.tune == "text" and args.rehearsal:
        raise ValueError(f"--tune text learns one offset of every text the copy reads: it takes no --rehearsal (got {args.rehearsal})")
    what += f"_tune-{args.tune}" if args.tune != "decoder" else ""
    output = Path(args.output) if args.output else default_output.with_name(f"{default_output.name}.adapt_{args.strategy}_{what}.json")
    if output.is_dir():
        raise ValueError(f"--output {output} is a folder; give the path of a JSON file to write")
    check_folder(output.parent, f"the folder of --output {output}")
    module = _load_model(args)
    from tgdt.model.lightning import TGDTModule

    if not isinstance(module, TGDTModule):
        raise ValueError(f"{source} holds a {type(module).__name__}; tgdt adapt fine-tunes TG-DT checkpoints only")
    result = adapt(module, args.strategy, args.tasks, k=args.k, episodes=args.episodes, steps=args.steps, lr=args.lr,
                   batch_size=args.batch_size, seed=args.seed, eval_episodes=args.eval_episodes,
                   eval_seed=args.eval_seed, quality=args.quality, target=args.target,
                   retrieval=args.retrieval, rehearsal=args.rehearsal, share=args.share,
                   tune=args.tune, data_root=args.data_root)
    result["checkpoint" if args.ckpt_path else "model"] = source
    print(f"adapted ({args.strategy}, {what}, {args.steps} steps at lr {args.lr}) then " + format_result(result))
    print(f"written to {write_result(result, output)}")
    return 0


def _run_plot_embeddings(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from tgdt.embeddings import alignment_features, plot_embeddings
    from tgdt.model.lightning import TGDTModule
    from tgdt.utils.io import check_folder, write_text_atomic

    if args.segments < 1:
        raise ValueError(f"--segments must be positive, got {args.segments}")
    source, default_output = _model_source(args, ".embeddings.png")
    output = Path(args.output) if args.output else default_output
    if output.suffix != ".png":
        raise ValueError(f"--output {output} must be a .png file")
    check_folder(output.parent, f"the folder of --output {output}")
    module = _load_model(args)
    if not isinstance(module, TGDTModule):
        raise ValueError(f"{source} holds a {type(module).__name__}; only TG-DT has a text-behaviour space")
    features = alignment_features(module, args.segments, args.seed)
    plot_embeddings(features, output, args.seed)
    summary = {"benchmark": features["benchmark"], "source": source, "segments_per_task": args.segments, "seed": args.seed}
    for key in ("matched_cosine", "mismatched_cosine"):
        values = features[key]
        summary[key] = {"mean": float(values.mean()), "std": float(values.std())} if len(values) else None
    write_text_atomic(output.with_suffix(".json"), json.dumps(summary, indent=2) + "\n")
    print(f"written to {output} (and {output.with_suffix('.json').name}): matched cosine "
          f"{summary['matched_cosine']['mean']:.2f}" + (f", mismatched {summary['mismatched_cosine']['mean']:.2f}"
                                                         if summary["mismatched_cosine"] else ""))
    return 0


def _run_zoo_list(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from tgdt import zoo

    table = Table(title=f"tgdt zoo ({zoo.zoo_dir()})")
    table.add_column("model", no_wrap=True)
    for column in ("benchmark", "quality", "zero-shot (seeds)", "trained by"):
        table.add_column(column, overflow="fold")
    for name in zoo.model_names():
        e = zoo.model_entry(name)
        z = e["zero_shot"]
        table.add_row(name, e["benchmark"], e["quality"], f"{z['mean']:.1f} +- {z['std']:.1f} ({len(z['seeds'])})", e["trained_by"])
    Console().print(table)
    if not zoo.model_names():
        print("no pretrained models registered")
    return 0


def _run_zoo_info(args: argparse.Namespace) -> int:
    import json

    from tgdt import zoo

    entry = zoo.model_entry(args.name)
    print(json.dumps({k: v for k, v in entry.items() if k != "hyperparameters"}, indent=2))
    return 0


def _run_zoo_download(args: argparse.Namespace) -> int:
    from tgdt import zoo

    print(zoo.resolve_model(args.name))
    return 0


def _run_zoo_push(args: argparse.Namespace) -> int:
    import os

    from huggingface_hub import HfApi

    from tgdt import zoo

    folder = zoo.resolve_model(args.name)
    api = HfApi(endpoint=os.environ.get("HF_ENDPOINT"))
    api.create_repo(args.repo_id, private=args.private, exist_ok=True)
    info = api.upload_folder(repo_id=args.repo_id, folder_path=str(folder), commit_message=f"tgdt zoo: {args.name}")
    print(f"pushed {args.name} to {info}")
    return 0


def _add_dataclass_arguments(parser: argparse.ArgumentParser, module: str, name: str) -> None:
    """One --option per field of a config dataclass; its help is the comment beside the field."""
    import dataclasses
    import importlib
    import inspect
    import re

    config_cls = getattr(importlib.import_module(module), name)
    comments = dict(re.findall(r"^\s+(\w+):[^#\n]*#\s*(.+)$", inspect.getsource(config_cls), flags=re.M))
    parser.set_defaults(config_cls=config_cls)
    for field in dataclasses.fields(config_cls):
        flag = "--" + field.name.replace("_", "-")
        help_text = comments.get(field.name, "")
        if field.default is dataclasses.MISSING:
            parser.add_argument(flag, dest=field.name, required=True, help=help_text)
        else:
            parser.add_argument(flag, dest=field.name, type=type(field.default), default=field.default,
                                help=f"{help_text} (default {field.default})".replace("%", "%%"))


def _run_behaviour_train(args: argparse.Namespace) -> int:
    import dataclasses

    from tgdt.behaviour.sac import train

    config = args.config_cls(**{f.name: getattr(args, f.name) for f in dataclasses.fields(args.config_cls)})
    train(config, args.out, resume=args.resume)
    return 0


def _run_tasks(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from tgdt.tasks import describe_test_task, load_suite, load_task_stats, task_intent

    suite = load_suite(args.benchmark)
    stats = load_task_stats(args.stats, suite) if args.stats else None
    if args.from_data:
        stats = _training_stats_from_data(suite, args.from_data)
    console = Console()

    unit = f" ({suite.parameter_unit})" if suite.parameter_unit else ""
    table = Table(title=f"{suite.name}: {suite.family}, {suite.env_id}, {suite.episode_length}-step episodes")
    for column in ("task", "split", f"{suite.parameter_name}{unit}", "intent"):
        table.add_column(column, overflow="fold")
    for task in suite.task_ids:
        table.add_row(str(task), suite.split_of(task), str(suite.parameters[task]), task_intent(suite, task))
    console.print(table)
    console.print(f"train tasks ({len(suite.train_tasks)}): {list(suite.train_tasks)}")
    console.print(f"test tasks ({len(suite.test_tasks)}): {list(suite.test_tasks)}")

    console.print("\n[bold]Test descriptions[/bold]", highlight=False)
    if stats is None:
        console.print(
            escape(
                "(no training-task statistics given: [episode_length] and [expected_return] come from the "
                "training data; pass --from-data expert or --stats FILE)"
            ),
            highlight=False,
        )
    for task in suite.test_tasks:
        if stats is None:
            text = _template_with_open_statistics(suite, task)
        else:
            text = describe_test_task(suite, task, stats).text
        console.print(f"[bold]task {task}[/bold]: {escape(text)}", highlight=False, soft_wrap=True)
    return 0


def _training_stats_from_data(suite, quality: str) -> dict:
    """Each training task's statistics from its dataset on disk (test-task data is never read)."""
    from tgdt import zoo
    from tgdt.data.store import load_task_dataset
    from tgdt.tasks import TaskStats

    version = zoo.registry_version(suite.family)
    stats = {}
    for task in suite.train_tasks:
        data = load_task_dataset(suite.family, quality, task, version)
        stats[task] = TaskStats.from_episodes(data.returns.tolist(), data.lengths.tolist())
    return stats


def _template_with_open_statistics(suite, task: int) -> str:
    from tgdt.tasks.descriptions import TEMPLATE, task_intent, task_name

    return TEMPLATE.format(
        task_name=task_name(suite, task),
        task_intent=task_intent(suite, task),
        environment_description=suite.text.environment,
        episode_length="[episode_length]",
        expected_return="[expected_return]",
        trajectory_return="[expected_return]",
    )


if __name__ == "__main__":
    sys.exit(main())
