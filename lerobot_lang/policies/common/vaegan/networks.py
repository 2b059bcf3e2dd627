"""The networks shared by the four policies: VAE-GAN visual network, task attention, LSTM-MDN motor network.

Shapes follow the authors' code (seed-systems-facts §3.3, §4.1) with the channel widths scaled down
by ``widths`` (their density-8 tower is 128-256-512-1024 at 128x128; see the configs):

* :class:`ConvEncoder` E: four 4x4 stride-2 convs (BN, leaky ReLU) to H/16 x W/16, then the mean and
  log-sigma heads of size d_z (log-sigma through tanh, as the code). With ``task_dim`` the task
  one-hot is mapped to a few feature maps concatenated after the second conv ("somewhere in the
  middle of the CNN layers", Fig. 5.2; Pay-Attention's Encoder_text_tower). With ``keypoints`` K
  (ours, not the authors'), also the expected (x, y) of K learned maps over those H/4 x W/4 features
  (lerobot's ``SpatialSoftmax``), which the motor network reads beside z: where things are, in
  coordinates that do not depend on the scene's layout (RESULTS.md, issues 15 and 16); with
  ``keypoints_film`` the task scales the features they read (FiLM), so a keypoint can follow the
  instructed object.
* :class:`Generator` G: z -> H/16 x W/16 map -> four 4x4 stride-2 deconvs -> ``n_images`` RGB images
  in [0, 1] (TFA and ASOR-EA generate [frame ; masked frame], the code's 6-channel output).
* :class:`Discriminator` D: four 4x4 stride-2 convs; its last conv features ``f_D`` (feature matching,
  eq 4.6) and two heads with |s|+1 and |c|+1 logits, class 0 being "fake" (as the code).
* :class:`TaskAttention`: ASOR-EA's explicit attention (eqs 5.8-5.10) with the pooled-feature
  shape/colour classifiers; also TFA's optional learned teacher.
* :class:`MotorMDN`: 3 LSTM layers with LayerNorm before each and skip connections (layers 2 and 3
  see [x ; h_prev]), an MDN head on [h1 ; h2 ; h3] (Fig. 4.4).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from lerobot.policies.diffusion.modeling_diffusion import SpatialSoftmax
from torch import nn


def down(in_channels: int, out_channels: int, norm: bool = True) -> nn.Sequential:
    """4x4 stride-2 conv (halves H and W), BatchNorm, leaky ReLU 0.2."""
    layers = [nn.Conv2d(in_channels, out_channels, 4, 2, 1)]
    if norm:
        layers.append(nn.BatchNorm2d(out_channels))
    return nn.Sequential(*layers, nn.LeakyReLU(0.2))


def up(in_channels: int, out_channels: int) -> nn.Sequential:
    """4x4 stride-2 transposed conv (doubles H and W), BatchNorm, ReLU."""
    return nn.Sequential(nn.ConvTranspose2d(in_channels, out_channels, 4, 2, 1), nn.BatchNorm2d(out_channels), nn.ReLU())


class ConvEncoder(nn.Module):
    """E(x[, task]) -> (mu_z, log_sigma_z, keypoints), eq 4.1 / 5.7; keypoints (N, 2K), empty when K = 0."""

    def __init__(self, image_shape: tuple[int, int, int], widths: tuple[int, ...], latent_dim: int,
                 task_dim: int = 0, task_channels: int = 8, keypoints: int = 0, keypoints_film: bool = False):
        super().__init__()
        channels, height, width = image_shape
        w1, w2, w3, w4 = widths
        self.task_maps = nn.Linear(task_dim, task_channels) if task_dim else None
        self.stem = nn.Sequential(down(channels, w1, norm=False), down(w1, w2))
        middle = w2 + (task_channels if task_dim else 0)
        self.body = nn.Sequential(down(middle, w3), down(w3, w4))
        flat = w4 * (height // 16) * (width // 16)
        self.mu = nn.Linear(flat, latent_dim)
        self.log_sigma = nn.Linear(flat, latent_dim)
        self.keypoints = SpatialSoftmax((middle, height // 4, width // 4), num_kp=keypoints) if keypoints else None
        # FiLM: the task scales each of the stem's channels the keypoints read, so that their 1x1 conv's
        # weights depend on the task; the task's constant maps alone shift every cell's logit alike and
        # cancel in the soft arg-max. Starts at the identity (zero weights and bias).
        self.keypoint_film = nn.Linear(task_dim, w2) if keypoints and keypoints_film and task_dim else None
        if self.keypoint_film is not None:
            nn.init.zeros_(self.keypoint_film.weight)
            nn.init.zeros_(self.keypoint_film.bias)

    def forward(self, image: torch.Tensor, task: torch.Tensor | None = None) -> tuple[torch.Tensor, ...]:
        stem = features = self.stem(image)
        if self.task_maps is not None:
            maps = self.task_maps(task)[:, :, None, None].expand(-1, -1, *features.shape[-2:])
            features = torch.cat([features, maps], dim=1)
        flat = self.body(features).flatten(1)
        return self.heads(flat) + (self._keypoints(stem, features, task),)

    def heads(self, flat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.mu(flat), torch.tanh(self.log_sigma(flat))  # tanh-bounded log sigma, as the code

    def _keypoints(self, stem: torch.Tensor, features: torch.Tensor, task: torch.Tensor | None) -> torch.Tensor:
        """(N, 2K) soft arg-max coordinates over the middle features; (N, 0) without keypoints."""
        if self.keypoints is None:
            return features.new_zeros(features.shape[0], 0)
        if self.keypoint_film is not None:
            scaled = stem * (1.0 + self.keypoint_film(task))[:, :, None, None]
            features = torch.cat([scaled, features[:, stem.shape[1]:]], dim=1)
        return self.keypoints(features).flatten(1)


class Generator(nn.Module):
    """G(z) -> ``n_images`` images of ``image_shape`` in [0, 1]."""

    def __init__(self, image_shape: tuple[int, int, int], widths: tuple[int, ...], latent_dim: int, n_images: int = 1):
        super().__init__()
        channels, height, width = image_shape
        w1, w2, w3, w4 = widths
        self.n_images, self.channels = n_images, channels
        self.start = (w4, height // 16, width // 16)
        self.project = nn.Sequential(nn.Linear(latent_dim, w4 * (height // 16) * (width // 16)), nn.ReLU())
        self.body = nn.Sequential(up(w4, w3), up(w3, w2), up(w2, w1), nn.ConvTranspose2d(w1, channels * n_images, 4, 2, 1))

    def forward(self, z: torch.Tensor) -> list[torch.Tensor]:
        images = torch.sigmoid(self.body(self.project(z).view(-1, *self.start)))
        return list(images.split(self.channels, dim=1))


class Discriminator(nn.Module):
    """D(x) -> (shape logits |s|+1, colour logits |c|+1, features f_D); logit 0 is "fake"."""

    def __init__(self, image_shape: tuple[int, int, int], widths: tuple[int, ...], n_shapes: int, n_colours: int):
        super().__init__()
        channels, height, width = image_shape
        w1, w2, w3, w4 = widths
        self.features = nn.Sequential(down(channels, w1, norm=False), down(w1, w2, norm=False),
                                      down(w2, w3, norm=False), down(w3, w4, norm=False))
        flat = w4 * (height // 16) * (width // 16)
        self.shape_head = nn.Linear(flat, n_shapes + 1)
        self.colour_head = nn.Linear(flat, n_colours + 1)

    def forward(self, image: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        features = self.features(image)
        flat = features.flatten(1)
        return self.shape_head(flat), self.colour_head(flat), features


def threshold_attention(p: torch.Tensor, threshold: float) -> torch.Tensor:
    """p_TFA = ReLU(p - t) (eq 5.10), divided by 1 - t so that attended cells reach 1.

    Cells with p <= t are exactly 0, so the masked frame carries nothing from them. (The ASOR code
    rescales with clip(100 * L2normalize(.), 0, 1) instead, which saturates almost every attended
    cell at 1 and so cuts their gradient; the linear rescale keeps eq 5.10's gradient.)
    """
    return F.relu(p - threshold) / (1.0 - threshold)


class TaskAttention(nn.Module):
    """Task-conditioned spatial attention over a ``grid`` x ``grid`` map (ASOR-EA, eqs 5.8-5.10).

    ``forward`` returns the thresholded map p_TFA (B, 1, g, g) and the shape/colour logits of the
    attention-pooled features p_f = sum_k p_TFA_k * phi_k (the classifiers tau_1, tau_2).
    """

    def __init__(self, image_channels: int, widths: tuple[int, int], task_dim: int, psi_dim: int, grid: int,
                 threshold: float, n_shapes: int, n_colours: int):
        super().__init__()
        w1, w2 = widths
        self.grid, self.threshold = grid, threshold
        self.features = nn.Sequential(down(image_channels, w1, norm=False), down(w1, w2),
                                      nn.Conv2d(w2, w2, 3, 1, 1), nn.BatchNorm2d(w2), nn.LeakyReLU(0.2))
        self.w_f = nn.Conv2d(w2, psi_dim, 1)
        self.task_mlp = nn.Sequential(nn.Linear(task_dim, psi_dim), nn.LeakyReLU(0.2), nn.Linear(psi_dim, psi_dim))
        self.w_p = nn.Conv2d(psi_dim, 1, 1)
        # Start with every cell above t (sigmoid(1) = 0.73): cells below t get no gradient (eq 5.10's
        # ReLU), so a map that starts mostly closed could never open; the L1 term closes what is unused.
        nn.init.constant_(self.w_p.bias, 1.0)
        self.shape_head = nn.Sequential(nn.Linear(w2, psi_dim), nn.LeakyReLU(0.2), nn.Linear(psi_dim, n_shapes))
        self.colour_head = nn.Sequential(nn.Linear(w2, psi_dim), nn.LeakyReLU(0.2), nn.Linear(psi_dim, n_colours))

    def forward(self, image: torch.Tensor, task: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        phi = self.features(image)
        if phi.shape[-2:] != (self.grid, self.grid):  # already g x g at the CPU preset's 32² (the pool costs 5 % a step)
            phi = F.adaptive_avg_pool2d(phi, self.grid)  # (B, d_phi, g, g): K = g*g regions
        psi = torch.tanh(self.w_f(phi) + self.task_mlp(task)[:, :, None, None])  # eq 5.8
        attention = threshold_attention(torch.sigmoid(self.w_p(psi)), self.threshold)  # eqs 5.9, 5.10
        pooled = (phi * attention).sum(dim=(2, 3))
        return attention, self.shape_head(pooled), self.colour_head(pooled)


def apply_attention(image: torch.Tensor, attention: torch.Tensor) -> torch.Tensor:
    """M = O (x) p_TFA with the map bilinearly upsampled to the image (as the code)."""
    return image * F.interpolate(attention, size=image.shape[-2:], mode="bilinear", align_corners=False)


class MotorMDN(nn.Module):
    """3-layer LSTM with LayerNorm and skip connections, MDN head with K Gaussians (Fig. 4.4): isotropic
    (one sigma per component, the authors') or ``diagonal`` (one sigma per component and output)."""

    def __init__(self, input_dim: int, hidden: int, n_components: int, output_dim: int, n_layers: int = 3,
                 diagonal: bool = False):
        super().__init__()
        self.n_components, self.output_dim = n_components, output_dim
        self.sigma_dim = output_dim if diagonal else 1
        sizes = [input_dim] + [input_dim + hidden] * (n_layers - 1)
        self.norms = nn.ModuleList(nn.LayerNorm(size) for size in sizes)
        self.lstms = nn.ModuleList(nn.LSTM(size, hidden, batch_first=True) for size in sizes)
        self.head = nn.Linear(n_layers * hidden, n_components * (1 + output_dim + self.sigma_dim))

    def forward(self, x: torch.Tensor, memory: list | None = None):
        """x (B, T, input_dim) -> (logit_pi (B,T,K), mu (B,T,K,D), sigma (B,T,K) or diagonal (B,T,K,D), memory)."""
        outputs, new_memory = [], []
        for i, (norm, lstm) in enumerate(zip(self.norms, self.lstms, strict=True)):
            layer_input = x if i == 0 else torch.cat([x, outputs[-1]], dim=-1)
            out, state = lstm(norm(layer_input), None if memory is None else memory[i])
            outputs.append(out)
            new_memory.append(state)
        params = self.head(torch.cat(outputs, dim=-1))
        k, d = self.n_components, self.output_dim
        logit_pi, mu, sigma = params.split([k, k * d, k * self.sigma_dim], dim=-1)
        sigma = F.softplus(sigma) + 1e-3
        if self.sigma_dim > 1:
            sigma = sigma.unflatten(-1, (k, self.sigma_dim))
        return logit_pi, mu.unflatten(-1, (k, d)), sigma, new_memory
