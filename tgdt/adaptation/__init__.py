"""Adapting a trained TG-DT to one test task: the paper's two methods, as Lightning callbacks.

- :class:`DataSharing` (description-guided data sharing, the paper's section 4): the K training
  trajectories whose descriptions lie nearest the test task's description in the trained text space
  (TBC's normalised [CLS] feature), each re-described as the test task at its own return; no
  test-task data is read, so the result is still zero-shot. K = 0 is plain zero-shot.
- :class:`FewShotFinetune`: n trajectories of the test task itself
  (:meth:`~tgdt.data.datamodule.OfflineDataModule.few_shot_episodes`, the only door to test-task data).

Both fine-tune the decoder alone with the DT loss (see :data:`DECODER` for what that is; few-shot's
``tune="text"`` learns an offset of the text tokens instead, every weight frozen), on a copy:
:func:`adapt` copies the pretrained model once per test task and evaluates each copy on its own task
through the same batched evaluation as ``tgdt test``; ``tgdt adapt`` is its command.
"""

from tgdt.adaptation.callbacks import DECODER, DataSharing, DecoderFinetuning, FewShotFinetune
from tgdt.retrieval import nearest_trajectories, text_features
from tgdt.adaptation.run import STRATEGIES, adapt

__all__ = ["DECODER", "DataSharing", "DecoderFinetuning", "FewShotFinetune", "STRATEGIES", "adapt",
           "nearest_trajectories", "text_features"]
