"""lerobot-lang: language-conditioned imitation learning for LeRobot.

Importing the package registers ``--env.type=lang_tabletop`` (and, as they land, the policy types).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from lerobot_lang import envs  # noqa: E402,F401
