"""Shim imported by lerobot's plugin discovery (distribution name ``lerobot_policy_lang``).

``register_third_party_plugins()`` (run by lerobot-train / lerobot-eval) imports this module; it
registers the env and the policy configs.
"""

import lerobot_lang.envs  # noqa: F401  registers --env.type=lang_tabletop and the gym id
import lerobot_lang.policies.languagepolicies  # noqa: F401  registers --policy.type=languagepolicies
import lerobot_lang.policies.fcvn  # noqa: F401  registers --policy.type=fcvn
import lerobot_lang.policies.rvlnbert  # noqa: F401  registers --policy.type=rvlnbert
import lerobot_lang.policies.vaegan_mdn  # noqa: F401  registers --policy.type=vaegan_mdn (the "[56]" baseline)
import lerobot_lang.policies.tfa  # noqa: F401  registers --policy.type=tfa
import lerobot_lang.policies.asor_ia  # noqa: F401  registers --policy.type=asor_ia
import lerobot_lang.policies.asor_ea  # noqa: F401  registers --policy.type=asor_ea
