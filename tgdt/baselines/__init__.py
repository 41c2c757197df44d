"""Baselines trained on the same data, with the same budget and evaluation path as TG-DT.

- :class:`~tgdt.baselines.prompt_dt.PromptDTModule`: Prompt-DT (privileged: a test-task demonstration);
- :class:`~tgdt.baselines.language_bc.LanguageBCModule`: language-conditioned BC (FiLM, BC-Z style);
- the multi-task DT with no task information: TG-DT's text-off control (``--model.text false``);
- :class:`~tgdt.baselines.oracle.OracleDTModule`: the DT told the true task (a reference, not a competitor).

Each is a :class:`tgdt.model.zero_shot.ZeroShotModule`, trained by ``tgdt fit --config
conf/baselines/<baseline>/<benchmark>.yaml`` and evaluated by the validation / test loops and
``tgdt test --ckpt_path``.
"""
