"""Every policy type's optimizer preset can be torch's fused Adam / AdamW, and lerobot's config parser knows it."""

from __future__ import annotations

import draccus
import pytest
import torch
from lerobot.optim import OptimizerConfig

import lerobot_policy_lang  # noqa: F401  (registers the policy types)
from lerobot_lang.policies.asor_ea.configuration_asor_ea import AsorEAConfig
from lerobot_lang.policies.asor_ia.configuration_asor_ia import AsorIAConfig
from lerobot_lang.policies.common.optimizers import FusedAdamConfig
from lerobot_lang.policies.fcvn.configuration_fcvn import FCVNConfig
from lerobot_lang.policies.languagepolicies.configuration_languagepolicies import (
    LanguagePoliciesConfig,
)
from lerobot_lang.policies.rvlnbert.configuration_rvlnbert import RVLNBertConfig
from lerobot_lang.policies.tfa.configuration_tfa import TFAConfig
from lerobot_lang.policies.vaegan_mdn.configuration_vaegan_mdn import VaeGanMdnConfig

TYPES = (AsorEAConfig, AsorIAConfig, FCVNConfig, LanguagePoliciesConfig, RVLNBertConfig, TFAConfig, VaeGanMdnConfig)


@pytest.mark.parametrize("config_class", TYPES, ids=lambda c: c.__name__)
def test_every_type_takes_the_fused_optimizer_on_request_with_its_own_settings(config_class):
    config = config_class()
    preset = config.get_optimizer_preset()
    optimizer = preset.build([torch.nn.Parameter(torch.zeros(3))])
    assert optimizer.defaults["fused"] is False  # the default: torch's loop, as lerobot's own presets
    assert optimizer.defaults["lr"] == config.optimizer_lr
    config.optimizer_fused = True  # --policy.optimizer_fused=true: the fused kernel
    assert config.get_optimizer_preset().build([torch.nn.Parameter(torch.zeros(3))]).defaults["fused"] is True


def test_the_fused_preset_round_trips_through_lerobots_config_parser():
    encoded = draccus.encode(FusedAdamConfig(lr=3e-4, fused=False))
    decoded = draccus.decode(OptimizerConfig, {"type": "fused_adam", **encoded})
    assert isinstance(decoded, FusedAdamConfig)
    assert (decoded.lr, decoded.fused) == (3e-4, False)


def test_a_fused_step_equals_the_loop():
    torch.manual_seed(0)
    weights = [torch.randn(4, 3), torch.randn(5)]
    grads = [torch.randn_like(w) for w in weights]
    results = []
    for fused in (False, True):
        params = [torch.nn.Parameter(w.clone()) for w in weights]
        optimizer = FusedAdamConfig(lr=1e-2, weight_decay=0.1, fused=fused).build(params)
        for _ in range(3):
            for p, g in zip(params, grads, strict=True):
                p.grad = g.clone()
            optimizer.step()
        results.append([p.detach() for p in params])
    for loop, fused in zip(*results, strict=True):
        torch.testing.assert_close(loop, fused)


@pytest.mark.parametrize("config_class", (VaeGanMdnConfig, TFAConfig, AsorIAConfig, AsorEAConfig),
                         ids=lambda c: c.__name__)
def test_the_vaegan_familys_cosine_decay_ends_at_its_floor_and_stays(config_class):
    assert config_class().get_scheduler_preset() is None  # the default: the authors' constant rate
    config = config_class(optimizer_lr=1e-3, scheduler_decay_steps=10, scheduler_decay_lr=1e-5)
    optimizer = config.get_optimizer_preset().build([torch.nn.Parameter(torch.zeros(3))])
    scheduler = config.get_scheduler_preset().build(optimizer, num_training_steps=1_000_000)
    rates = []
    for _ in range(15):
        rates.append(optimizer.param_groups[0]["lr"])
        optimizer.step()
        scheduler.step()
    assert rates[0] == pytest.approx(1e-3)
    assert all(a > b for a, b in zip(rates[:10], rates[1:11], strict=True))  # falls every step of the decay
    assert rates[10:] == pytest.approx([1e-5] * 5)  # then flat at the floor
    with pytest.raises(ValueError, match="scheduler_decay_steps"):
        config_class(scheduler_decay_steps=-1)
