"""The ``tgdt`` command line.

    tgdt tasks --benchmark cheetah_vel          # a benchmark's tasks, split and test descriptions
    tgdt tasks --benchmark ml10 --stats s.json  # test descriptions from measured training statistics

Each subcommand imports what it needs when it runs, so ``tgdt --help`` stays fast.
"""

from __future__ import annotations

import argparse
import sys
from typing import Sequence


def main(argv: Sequence[str] | None = None) -> int:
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
    tasks.set_defaults(run=_run_tasks)

    behaviour = commands.add_parser("behaviour", help="train the behaviour policies that collect the offline data")
    behaviour_commands = behaviour.add_subparsers(dest="behaviour_command", metavar="ACTION", required=True)
    train = behaviour_commands.add_parser("train", help="task-conditioned SAC over all tasks of a MuJoCo family")
    _add_dataclass_arguments(train, "tgdt.behaviour.sac", "SACConfig")
    train.add_argument("--out", required=True, help="run folder: log.jsonl, checkpoints/, resume.pt")
    train.add_argument("--resume", action="store_true", help="continue the run in --out from its resume.pt")
    train.set_defaults(run=_run_behaviour_train)
    return parser


def _add_dataclass_arguments(parser: argparse.ArgumentParser, module: str, name: str) -> None:
    """One --option per field of a config dataclass, its comment-free default shown in --help."""
    import dataclasses
    import importlib

    config_cls = getattr(importlib.import_module(module), name)
    parser.set_defaults(config_cls=config_cls)
    for field in dataclasses.fields(config_cls):
        flag = "--" + field.name.replace("_", "-")
        if field.default is dataclasses.MISSING:
            parser.add_argument(flag, dest=field.name, required=True)
        else:
            parser.add_argument(flag, dest=field.name, type=type(field.default), default=field.default,
                                help=f"default {field.default}")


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
                "training data; pass --stats FILE)"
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
