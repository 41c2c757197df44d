"""tgdt: text-guided offline meta-RL with the Text-Guided Decision Transformer (TG-DT).

Kept import-light on purpose: ``import tgdt`` loads nothing heavy, the subpackages
(``tgdt.tasks``, ``tgdt.envs``, ...) load what they need.
"""

__version__ = "0.1.0"
