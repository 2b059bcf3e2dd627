"""Policy types for lerobot (``--policy.type=...``); each lives in its own folder, as lerobot's own policies.

* ``languagepolicies``: LanguagePolicies (Stepputtis et al., 2020), one-shot, and seed 002's adaptive variant.
* ``fcvn``: Deb's frame-difference visual controller, Baseline 1 (language) and the LP-attention variant.
* ``rvlnbert``: a recurrent VLN-BERT-style state-token transformer for the tabletop.
* ``vaegan_mdn``: the "[56]" VAE-GAN + LSTM-MDN baseline (Rahmatizadeh et al. 2018).
* ``tfa``: Task-Focused Attention (Pay Attention!, seed 001 chapter 4).
* ``asor_ia``: ASOR with implicit attention (seed 001 chapter 5).
* ``asor_ea``: ASOR with explicit attention (seed 001 chapter 5).

Each folder holds ``configuration_<type>.py``, ``modeling_<type>.py`` and ``processor_<type>.py``
and imports nothing from another policy folder: what several types share is in ``common/`` (the
feature-key constants, the state/action min-max processors, LP's text encoders, episode cache and
network, and ``common/vaegan/``, the base of the four VAE-GAN types).
"""
