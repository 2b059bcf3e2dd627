"""The ``lang_tabletop`` MuJoCo environment: registered with gymnasium and as a lerobot EnvConfig."""

import gymnasium as gym

from lerobot_lang.envs.configs import GYM_ID, LangTabletopEnvConfig
from lerobot_lang.envs.protocols import Protocol, parse_protocols
from lerobot_lang.envs.tabletop import ENV_FPS, MAX_EPISODE_STEPS, TASKS, LangTabletopEnv

if GYM_ID not in gym.registry:
    gym.register(id=GYM_ID, entry_point="lerobot_lang.envs.tabletop:LangTabletopEnv")

__all__ = ["ENV_FPS", "GYM_ID", "MAX_EPISODE_STEPS", "TASKS", "LangTabletopEnv", "LangTabletopEnvConfig",
           "Protocol", "parse_protocols"]
