"""Shim imported by lerobot's plugin discovery (distribution name ``lerobot_policy_lang``).

``register_third_party_plugins()`` (run by lerobot-train / lerobot-eval) imports this module; it
registers the env and the policy configs.
"""

import lerobot_lang.envs  # noqa: F401  registers --env.type=lang_tabletop and the gym id
import lerobot_lang.policies.languagepolicies  # noqa: F401  registers --policy.type=languagepolicies
