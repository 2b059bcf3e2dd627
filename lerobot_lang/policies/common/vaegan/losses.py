"""Losses of the VAE-GAN family: MDN NLL (eq 4.9), KL prior (eqs 4.7/5.7), GAN terms (eqs 4.2-4.6, 5.1-5.6)."""

from __future__ import annotations

import math
from contextlib import contextmanager

import torch
import torch.nn.functional as F
from torch import nn


def mdn_nll(logit_pi: torch.Tensor, mu: torch.Tensor, sigma: torch.Tensor, target: torch.Tensor,
            valid: torch.Tensor | None = None) -> torch.Tensor:
    """-log sum_i alpha_i N(J; mu_i, Sigma_i) (eq 4.9), per leading index.

    Shapes: logit_pi (..., K), mu (..., K, D), target (..., D), sigma (..., K) for the authors'
    isotropic Sigma_i = sigma_i^2 I, or (..., K, D) for a diagonal one. ``valid`` (..., D), optional:
    the density of the valid dims only (a chunk's commands past an episode's end are left out). The
    authors' code normalises with (D/2) log(2 pi sigma) instead of log(2 pi sigma^2) (§3.3, a quirk);
    this is the true mixture density of eq 4.9.
    """
    valid = torch.ones_like(target) if valid is None else valid.to(target.dtype)
    dims = valid.sum(-1, keepdim=True)  # (..., 1): broadcasts over the K components
    if sigma.ndim == mu.ndim:  # diagonal
        scaled = ((target.unsqueeze(-2) - mu) / sigma) ** 2
        log_gauss = (-0.5 * scaled - torch.log(sigma)) @ valid.unsqueeze(-1)
        log_gauss = log_gauss.squeeze(-1) - 0.5 * dims * math.log(2 * math.pi)
    else:
        squared = ((target.unsqueeze(-2) - mu) ** 2) @ valid.unsqueeze(-1)
        log_gauss = -0.5 * squared.squeeze(-1) / sigma**2 - dims * torch.log(sigma) - 0.5 * dims * math.log(2 * math.pi)
    return -torch.logsumexp(F.log_softmax(logit_pi, dim=-1) + log_gauss, dim=-1)


def mdn_mode(logit_pi: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
    """The authors' inference rule (§3.3): the mean of the most probable component.

    (Their ``logits x 2`` and ``softplus(sigma - 1)`` only sharpen the mixture; the argmax is unchanged.)
    """
    best = logit_pi.argmax(dim=-1)
    return mu.gather(-2, best[..., None, None].expand(*best.shape, 1, mu.shape[-1])).squeeze(-2)


def mdn_mixture_mean(logit_pi: torch.Tensor, mu: torch.Tensor) -> torch.Tensor:
    """The mixture's mean, sum_k softmax(logit_pi)_k mu_k (``mdn_readout="mean"``)."""
    return (torch.softmax(logit_pi, dim=-1)[..., None] * mu).sum(dim=-2)


def kl_to_standard_normal(mu: torch.Tensor, log_sigma: torch.Tensor) -> torch.Tensor:
    """KL(N(mu, sigma^2) || N(0, 1)) summed over d_z, averaged over the batch (eq 4.7)."""
    return 0.5 * (mu**2 + torch.exp(2 * log_sigma) - 1 - 2 * log_sigma).sum(-1).mean()


def sample_latent(mu: torch.Tensor, log_sigma: torch.Tensor) -> torch.Tensor:
    """z = mu + sigma * eps (reparameterised, as the code)."""
    return mu + torch.exp(log_sigma) * torch.randn_like(mu)


def class_loss(logits: tuple[torch.Tensor, torch.Tensor], labels: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
    """CE of the shape head + CE of the colour head (one term of eqs 4.2-4.5 / 5.1-5.4)."""
    return F.cross_entropy(logits[0], labels[0]) + F.cross_entropy(logits[1], labels[1])


def fake_labels(batch: int, device) -> tuple[torch.Tensor, torch.Tensor]:
    """The "fake" class (index 0 in both heads; real labels are shifted by one)."""
    zeros = torch.zeros(batch, dtype=torch.long, device=device)
    return zeros, zeros


@contextmanager
def frozen(module: nn.Module):
    """No gradients into ``module``'s parameters for the graph built inside (inputs still get them)."""
    flags = [p.requires_grad for p in module.parameters()]
    module.requires_grad_(False)
    try:
        yield module
    finally:
        for p, flag in zip(module.parameters(), flags, strict=True):
            p.requires_grad_(flag)
