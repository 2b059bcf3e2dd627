"""The VAE-GAN + LSTM-MDN base shared by ``vaegan_mdn``, ``tfa``, ``asor_ia`` and ``asor_ea`` (seed 001).

* ``configuration_vaegan_base``: the fields the four configs share (``VaeGanMdnBaseConfig``);
* ``modeling_vaegan_base``: the training (two optimisers) and inference body (``VaeGanMdnFramework``);
* ``networks``, ``losses``: E, G, D, the task attention and the LSTM-MDN; the MDN, KL and GAN terms;
* ``task_codes``: the target object parsed from the sentence, as a one-hot and as labels.

Their processors are the shared min-max ones (``common.processor_minmax``).
"""
