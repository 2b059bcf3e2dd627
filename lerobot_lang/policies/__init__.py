"""Policy types for lerobot (``--policy.type=...``); each lives in its own folder.

* ``languagepolicies``: LanguagePolicies (Stepputtis et al., 2020) and its adaptive variant.
"""
