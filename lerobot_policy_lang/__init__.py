"""Shim imported by lerobot's plugin discovery (distribution name ``lerobot_policy_lang``)."""

import lerobot_lang  # noqa: F401  (registers the env and policy configs)
