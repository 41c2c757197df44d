"""``tgdt fit | validate | test --config conf/<benchmark>.yaml``: Lightning's CLI over TG-DT.

The model's input sizes and context length come from the data module (linked at instantiation),
so a config names the data module and the model's own options only. The model is TG-DT unless the
config (or ``--model.class_path``) names another tgdt model, e.g. a baseline of :mod:`tgdt.baselines`
(``conf/baselines/``); every one takes ``state_dim``, ``act_dim`` and ``context_length``. ``--print_config`` shows the
full resolved config; any key can be overridden (``--trainer.max_steps 100``); ``--ckpt_path``
resumes a fit or picks the checkpoint to validate / test. ``tgdt test --ckpt_path X`` without a
config evaluates a checkpoint on its own (see :func:`tgdt.cli`).
"""

from __future__ import annotations

import argparse
import logging
import sys
import warnings
from pathlib import Path
from typing import Sequence

from lightning.fabric.utilities.exceptions import MisconfigurationException
from lightning.pytorch.cli import LightningCLI

from tgdt.data.datamodule import OfflineDataModule
from tgdt.model.checks import check_checkpoint, check_eval_tasks, text_cache_dir
from tgdt.model.zero_shot import ZeroShotModule

# what a refused run may have written into a run folder it created: removed with the folder
_RUN_FOLDER_LEFTOVERS = {"config.yaml", "hparams.yaml"}


class TGDTCLI(LightningCLI):
    def add_arguments_to_parser(self, parser) -> None:
        for name in ("state_dim", "act_dim", "context_length"):
            parser.link_arguments(f"data.{name}", f"model.init_args.{name}", apply_on="instantiate")
        # a config whose model names no class_path (every conf/<benchmark>.yaml) configures TG-DT
        parser.set_defaults({"model": {"class_path": "tgdt.model.lightning.TGDTModule"}})

    def _parse_ckpt_path(self) -> None:
        ckpt_path = self.config[self.config.subcommand].get("ckpt_path") if self.config.get("subcommand") else None
        special = ckpt_path in ("last", "best", "hpc", "registry") or "://" in str(ckpt_path) or str(ckpt_path).startswith("registry:")
        if ckpt_path and not special:  # a missing, damaged or foreign file: one line, before Lightning starts
            check_checkpoint(ckpt_path)
        # Lightning rebuilds the model from the checkpoint's hyperparameters, over every option given; a model
        # option typed on this command line (``--model.dt_only_steps 200``) is what the user asked for: it wins
        sub = self.config.get("subcommand")
        init = self.config[sub]["model"].get("init_args") if sub and ckpt_path else None
        typed = {name: init[name] for name in _model_options_typed(self._argv) if init is not None and name in init}
        super()._parse_ckpt_path()
        for name, value in typed.items():
            self.config[sub]["model"]["init_args"][name] = value

    def parse_arguments(self, parser, args) -> None:
        self._argv = list(args) if args is not None else sys.argv[1:]
        super().parse_arguments(parser, args)

    def _set_seed(self) -> None:
        seed_log = logging.getLogger("lightning.fabric.utilities.seed")
        level = seed_log.level
        seed_log.setLevel(logging.WARNING)  # no "Seed set to 0" line (the seed is in the saved config)
        try:
            super()._set_seed()
        finally:
            seed_log.setLevel(level)

    def instantiate_trainer(self, **kwargs):
        # refused before the Trainer starts (and reports its devices), before any data is read or collected
        if isinstance(self.model, ZeroShotModule) and hasattr(self.datamodule, "suite"):
            check_eval_tasks(self.model.hparams.eval_tasks, self.datamodule.suite.test_tasks, self.datamodule.benchmark)
        if self.subcommand == "fit":
            text_cache_dir()
        return super().instantiate_trainer(**kwargs)

    def _run_subcommand(self, subcommand: str) -> None:
        folders = [Path(self.trainer.default_root_dir)]
        folders += [Path(logger.log_dir) for logger in self.trainer.loggers if getattr(logger, "log_dir", None)]
        new = [p for folder in folders for p in _missing_folders(folder)]
        try:
            super()._run_subcommand(subcommand)
        except Exception:  # a refused run leaves no empty run folder behind
            for folder in sorted(set(new), key=lambda p: len(p.parts), reverse=True):
                _remove_if_unused(folder)
            raise


def _model_options_typed(argv: Sequence[str]) -> list[str]:
    """The model options named on a command line: ``--model.lr 1e-4``, ``--model.init_args.lr=1e-4`` -> ["lr"]."""
    names = []
    for token in argv:
        if token.startswith("--model."):
            name = token[len("--model."):].split("=", 1)[0].removeprefix("init_args.")
            if name and "." not in name and name not in ("class_path", "init_args", "dict_kwargs"):
                names.append(name)
    return names


def _missing_folders(path: Path) -> list[Path]:
    """``path`` and those of its parents that do not exist yet."""
    out = []
    for p in (path, *path.parents):
        if p.exists():
            break
        out.append(p)
    return out


def _remove_if_unused(folder: Path) -> None:
    if not folder.is_dir():
        return
    content = list(folder.iterdir())
    if all(p.is_file() and p.name in _RUN_FOLDER_LEFTOVERS for p in content):
        for p in content:
            p.unlink()
        folder.rmdir()


def run(argv: Sequence[str]) -> None:
    """Lightning's CLI; a bad command line or option value is a ``ValueError`` (one line in ``tgdt``)."""
    with warnings.catch_warnings():
        # tgdt's main() hands the command line over as args: nothing to warn about
        warnings.filterwarnings("ignore", message="LightningCLI's args parameter")
        try:
            TGDTCLI(
                ZeroShotModule,
                OfflineDataModule,
                subclass_mode_model=True,
                subclass_mode_data=True,
                args=list(argv),
                seed_everything_default=0,
                save_config_kwargs={"overwrite": True},
                parser_kwargs={"prog": "tgdt", "exit_on_error": False},
            )
        except argparse.ArgumentError as err:  # jsonargparse: a missing config, an unknown option, a wrong type
            raise ValueError(f"{_joined(err)} (see tgdt {argv[0] if argv else ''} --help)") from err
        except MisconfigurationException as err:  # Lightning's own option checks (e.g. --trainer.max_steps -5)
            raise ValueError(_joined(err)) from err


def _joined(err: Exception) -> str:
    """A multi-line report as one line: its first line, and the second when the first only names the key.

    An error inside the model's or data module's options (subclass mode) names the nested key:
    'Parser key "model.weight_tbc": Expected a <class 'float'>. Got value: nan', not jsonargparse's
    'Does not validate against any of the Union subtypes'.
    """
    import re

    lines = [line.strip().removeprefix("- ") for line in str(err).splitlines() if line.strip()]
    if not lines:
        return type(err).__name__
    outer = re.match(r'Parser key "([^"]+)":$', lines[0])
    problem = next((i for i, line in enumerate(lines) if line.startswith("Problem with given class_path")), None)
    if outer and problem is not None and problem + 1 < len(lines):
        inner = re.match(r'Parser key "([^"]+)":$', lines[problem + 1])
        if inner and problem + 2 < len(lines):
            return f'Parser key "{outer.group(1)}.{inner.group(1)}": {lines[problem + 2]}'
        return f'Parser key "{outer.group(1)}": {lines[problem + 1]}'
    return f"{lines[0]} {lines[1]}" if len(lines) > 1 and lines[0].endswith(":") else lines[0]
