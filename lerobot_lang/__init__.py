"""lerobot-lang: language-conditioned imitation learning for LeRobot.

Importing the package is cheap: it only defaults ``MUJOCO_GL=egl`` (headless rendering), so the
``lerobot-lang`` command starts fast. ``import lerobot_lang.envs`` registers
``--env.type=lang_tabletop`` and the gymnasium id; lerobot's plugin discovery does that through the
shim ``lerobot_policy_lang`` (and, as they land, registers the policy types there too).
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
