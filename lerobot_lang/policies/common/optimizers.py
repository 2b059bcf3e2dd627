"""Adam and AdamW with torch's fused kernel, as lerobot optimizer presets (``--optimizer.type``).

lerobot's ``adam`` / ``adamw`` build ``torch.optim.Adam(W)`` with torch's default implementation,
which on the CPU is a Python loop over the parameter tensors: 6-14 ms a step for our CPU presets
(0.2-1.5 M parameters in 54-110 tensors), against 1.3-4.0 ms fused
(``benchmarks/optimizer_step_time.py``; ``benchmarks/RESULTS.md``, issue 15). The update is the same algorithm (equal to float tolerance, not bit for bit); every policy type
of ours returns these presets from ``get_optimizer_preset``, with ``fused`` from the policy's
``optimizer_fused`` field: false by default (the loop, bit for bit what lerobot's presets do and what
every figure in RESULTS.md before 2026-12-23 20:00 trained with), ``--policy.optimizer_fused=true``
for the kernel. ``cosine_decay_preset``: the learning-rate schedule a policy may return from
``get_scheduler_preset`` (lerobot's own cosine decay; the VAE-GAN family's ``scheduler_decay_steps``).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.optim import (
    AdamConfig,
    AdamWConfig,
    CosineDecayWithWarmupSchedulerConfig,
    OptimizerConfig,
)


@OptimizerConfig.register_subclass("fused_adam")
@dataclass
class FusedAdamConfig(AdamConfig):
    """lerobot's ``adam`` with ``fused`` passed to ``torch.optim.Adam`` (its ``build`` passes every field)."""

    fused: bool = True
    """Use torch's fused Adam kernel (CPU, CUDA, MPS); false: torch's per-tensor loop."""


@OptimizerConfig.register_subclass("fused_adamw")
@dataclass
class FusedAdamWConfig(AdamWConfig):
    """lerobot's ``adamw`` with ``fused`` passed to ``torch.optim.AdamW``."""

    fused: bool = True
    """Use torch's fused AdamW kernel (CPU, CUDA, MPS); false: torch's per-tensor loop."""


def cosine_decay_preset(lr: float, decay_steps: int, decay_lr: float) -> CosineDecayWithWarmupSchedulerConfig | None:
    """lerobot's ``cosine_decay_with_warmup`` without warm-up, from ``lr`` to ``decay_lr`` over
    ``decay_steps`` steps and flat after; None (a constant rate) when ``decay_steps`` is 0.

    lerobot squeezes the decay into ``--steps`` when that is shorter, so a run stopped by ``--steps``
    ends at ``decay_lr`` either way; a time-boxed run should name the steps its box holds.
    """
    if decay_steps <= 0:
        return None
    return CosineDecayWithWarmupSchedulerConfig(num_warmup_steps=0, num_decay_steps=decay_steps, peak_lr=lr,
                                                decay_lr=decay_lr)
