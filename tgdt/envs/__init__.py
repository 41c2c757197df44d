"""Benchmark environments, registered with gymnasium on import.

    import gymnasium, tgdt.envs
    env = gymnasium.make("tgdt/CheetahVel-v0", task=3)      # or gymnasium.make("tgdt.envs:tgdt/CheetahVel-v0", task=3)

Every id takes ``task`` (a task id of the family's suite, see :mod:`tgdt.tasks`) and runs
200-step episodes unless ``max_episode_steps`` says otherwise.
"""

from gymnasium.envs.registration import register, registry

EPISODE_LENGTH = 200  # every benchmark's default episode length (the paper's, for MuJoCo too)

ENV_IDS = {
    "tgdt/CheetahDir-v0": "tgdt.envs.cheetah:CheetahDirEnv",
    "tgdt/CheetahVel-v0": "tgdt.envs.cheetah:CheetahVelEnv",
    "tgdt/AntDir-v0": "tgdt.envs.ant:AntDirEnv",
    "tgdt/MetaWorld-v0": "tgdt.envs.meta_world:MetaWorldTaskEnv",
}

# gymnasium's passive checker warns at every make that the hidden goal's bounds are [0, 0], which
# is intended (Meta-World's own ML environments are the same); tests/ run the full check_env instead.
_QUIET_CHECKER = {"tgdt/MetaWorld-v0"}

for _env_id, _entry_point in ENV_IDS.items():
    if _env_id not in registry:  # importing twice (e.g. through importlib.reload) must not warn
        register(
            id=_env_id,
            entry_point=_entry_point,
            max_episode_steps=EPISODE_LENGTH,
            disable_env_checker=_env_id in _QUIET_CHECKER,
        )
