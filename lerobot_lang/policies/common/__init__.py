"""What several policy types share; each policy folder imports from here, never from another policy.

Kept import-free: ``common.constants`` is read by the env and the viewers without torch or lerobot.

* ``constants``: feature keys and the detection-row layout (no imports at all);
* ``processor_minmax``: the state/action min-max pre/post-processors (LanguagePolicies' shared,
  widened range) of every type;
* ``text_encoding``: LP's vocabularies, word embeddings and sentence GRU, and the batch's sentences;
* ``episodes``: whole training episodes (or their first frames) read from a dataset and its sidecar;
* ``lp_network``: LanguagePolicies' network (language, attention, controller), reused by FCVN;
* ``optimizers``: lerobot's Adam / AdamW presets with torch's fused kernel (every type's preset);
* ``vaegan/``: the VAE-GAN + LSTM-MDN base of ``vaegan_mdn``, ``tfa``, ``asor_ia`` and ``asor_ea``.
"""
