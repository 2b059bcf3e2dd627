"""The ``lang_tabletop`` MuJoCo environment, registered with gymnasium (importing it does not import lerobot).

lerobot's ``--env.type=lang_tabletop`` is :mod:`lerobot_lang.envs.configs`, registered by the plugin
shim ``lerobot_policy_lang``; lerobot then imports this package (the config's ``package_name``) to make envs.
"""

import gymnasium as gym

from lerobot_lang.envs.tabletop import ENV_FPS, LangTabletopEnv
from lerobot_lang.tasks import (
    GYM_ID,
    MAX_EPISODE_STEPS,
    TASKS,
    Protocol,
    parse_protocols,
)

if GYM_ID not in gym.registry:
    gym.register(id=GYM_ID, entry_point="lerobot_lang.envs.tabletop:LangTabletopEnv")

__all__ = ["ENV_FPS", "GYM_ID", "MAX_EPISODE_STEPS", "TASKS", "LangTabletopEnv", "Protocol", "parse_protocols"]
