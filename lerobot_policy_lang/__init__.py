"""Shim imported by lerobot's plugin discovery (distribution name ``lerobot_policy_lang``).

``register_third_party_plugins()`` (run by lerobot-train / lerobot-eval) imports this module; it
registers the env and the policy configs.
"""

from lerobot_lang import frame_cache, video_backend

video_backend.install()  # one line instead of torchcodec's traceback on machines without FFmpeg
frame_cache.install()  # --dataset.video_backend=frame_cache: decoded frames on disk, delta windows in one read

import lerobot_lang.envs  # noqa: E402, F401  registers the gym id
import lerobot_lang.envs.configs  # noqa: E402, F401  registers --env.type=lang_tabletop
import lerobot_lang.policies.asor_ea  # noqa: E402, F401  registers --policy.type=asor_ea
import lerobot_lang.policies.asor_ia  # noqa: E402, F401  registers --policy.type=asor_ia
import lerobot_lang.policies.fcvn  # noqa: E402, F401  registers --policy.type=fcvn
import lerobot_lang.policies.languagepolicies  # noqa: E402, F401  registers --policy.type=languagepolicies
import lerobot_lang.policies.rvlnbert  # noqa: E402, F401  registers --policy.type=rvlnbert
import lerobot_lang.policies.tfa  # noqa: E402, F401  registers --policy.type=tfa
import lerobot_lang.policies.vaegan_mdn  # noqa: E402, F401  registers --policy.type=vaegan_mdn (the "[56]" baseline)
