"""``tgdt fit | validate | test --config conf/<benchmark>.yaml``: Lightning's CLI over TG-DT.

The model's input sizes and context length come from the data module (linked at instantiation),
so a config names the data module and the model's own options only. ``--print_config`` shows the
full resolved config; any key can be overridden (``--trainer.max_steps 100``); ``--ckpt_path``
resumes a fit or picks the checkpoint to validate / test. ``tgdt test --ckpt_path X`` without a
config evaluates a checkpoint on its own (see :func:`tgdt.cli`).
"""

from __future__ import annotations

from typing import Sequence

from lightning.pytorch.cli import LightningCLI

from tgdt.data.datamodule import OfflineDataModule
from tgdt.model.lightning import TGDTModule


class TGDTCLI(LightningCLI):
    def add_arguments_to_parser(self, parser) -> None:
        for name in ("state_dim", "act_dim", "context_length"):
            parser.link_arguments(f"data.{name}", f"model.{name}", apply_on="instantiate")


def run(argv: Sequence[str]) -> None:
    TGDTCLI(
        TGDTModule,
        OfflineDataModule,
        subclass_mode_data=True,
        args=list(argv),
        seed_everything_default=0,
        save_config_kwargs={"overwrite": True},
        parser_kwargs={"prog": "tgdt"},
    )
