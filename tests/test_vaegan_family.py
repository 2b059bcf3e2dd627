"""The VAE-GAN + LSTM-MDN family (``vaegan_mdn``, ``tfa``, ``asor_ia``, ``asor_ea``): its numerics, the
two optimisers under one lerobot optimizer, task conditioning, attention, save/load, the name contract
and the loop through unmodified lerobot-train / lerobot-eval (tiny models, 32x32 images)."""

import datetime
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_lang.policies.asor_ea import AsorEAConfig, AsorEAPolicy
from lerobot_lang.policies.asor_ia import AsorIAConfig, AsorIAPolicy
from lerobot_lang.policies.common.vaegan.losses import (
    class_loss,
    mdn_mixture_mean,
    mdn_mode,
    mdn_nll,
)
from lerobot_lang.policies.common.vaegan.modeling_vaegan_base import (
    in_one_pass,
    sample_and_prior,
)
from lerobot_lang.policies.common.vaegan.networks import (
    ConvEncoder,
    Generator,
    MotorMDN,
    TaskAttention,
    apply_attention,
    threshold_attention,
)
from lerobot_lang.policies.common.vaegan.task_codes import (
    N_CLASSES,
    N_COLOURS,
    N_SHAPES,
    object_labels,
    target_box_masks,
    target_class_ids,
    task_one_hot,
)
from lerobot_lang.policies.tfa import TFAConfig, TFAPolicy
from lerobot_lang.policies.vaegan_mdn import VaeGanMdnConfig, VaeGanMdnPolicy

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
CAM = "observation.images.top"
OBJECTS = "observation.objects"
STREAMS = ("_asor_da", "_asor_e", "_asor_ea", "_asor_eac")
TYPES = {"vaegan_mdn": (VaeGanMdnConfig, VaeGanMdnPolicy), "tfa": (TFAConfig, TFAPolicy),
         "asor_ia": (AsorIAConfig, AsorIAPolicy), "asor_ea": (AsorEAConfig, AsorEAPolicy)}
FEATURES = {
    OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(7,)),
    OBJECTS: PolicyFeature(type=FeatureType.STATE, shape=(30,)),  # 6 detection rows of 5, flat
    **{CAM + s: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 32, 32)) for s in ("", *STREAMS)},
}
ACTIONS = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
# A red cup (21) top-left, a blue cup (23) top-right, a yellow bowl (2), three empty rows.
SCENE = torch.tensor([[21, 0.1, 0.1, 0.3, 0.3], [23, 0.1, 0.7, 0.3, 0.9], [3, 0.7, 0.4, 0.9, 0.6]] + [[0] * 5] * 3,
                     dtype=torch.float32)
TINY = {"device": "cpu", "widths": (8, 8, 16, 16), "latent_dim": 8, "motor_hidden": 16, "mdn_components": 3,
        "attention_grid": 8}


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Tiny nets on a shared 2-core machine: 2 torch threads spin against each other (~50x slower)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def make_policy(policy_type: str, **overrides):
    config_cls, policy_cls = TYPES[policy_type]
    settings = {k: v for k, v in {**TINY, **overrides}.items() if k in config_cls.__dataclass_fields__}
    torch.manual_seed(0)
    config = config_cls(input_features=dict(FEATURES), output_features=dict(ACTIONS), **settings)
    return policy_cls(config)


def observation(task="pick the red cup", batch=1, seed=0) -> dict:
    g = torch.Generator().manual_seed(seed)
    return {CAM: torch.rand(batch, 3, 32, 32, generator=g), OBS_STATE: torch.rand(batch, 7, generator=g) * 2 - 1,
            OBJECTS: SCENE.reshape(-1).expand(batch, 30).clone(), "task": [task] * batch}


def training_batch(batch=2, steps=2, seed=0) -> dict:
    g = torch.Generator().manual_seed(seed)
    out = {CAM + s: torch.rand(batch, steps, 3, 32, 32, generator=g) for s in ("", *STREAMS)}
    out.update({OBS_STATE: torch.rand(batch, steps, 7, generator=g), ACTION: torch.rand(batch, steps, 7, generator=g),
                OBJECTS: SCENE.reshape(-1).expand(batch, steps, 30).clone(), f"{ACTION}_is_pad": torch.zeros(batch, steps, dtype=torch.bool),
                "task": ["pick the red cup", "pick up the blue cup"][:batch]})
    return out


# ---------------------------------------------------------------------------------------- numerics


def test_mdn_nll_matches_a_hand_computed_mixture():
    logit_pi = torch.tensor([0.3, -0.2])
    mu = torch.tensor([[0.0, 1.0], [2.0, -1.0]])
    sigma = torch.tensor([0.5, 2.0])
    y = torch.tensor([0.4, 0.2])
    pi = np.exp([0.3, -0.2]) / np.exp([0.3, -0.2]).sum()

    def gauss(x, m, s):
        return math.exp(-((x - m) ** 2) / (2 * s * s)) / math.sqrt(2 * math.pi * s * s)

    density = sum(pi[k] * gauss(0.4, mu[k, 0].item(), sigma[k].item()) * gauss(0.2, mu[k, 1].item(), sigma[k].item())
                  for k in range(2))
    assert mdn_nll(logit_pi, mu, sigma, y).item() == pytest.approx(-math.log(density), rel=1e-5)
    # Inference takes the mean of the most probable component (seed-systems-facts §3.3).
    assert torch.equal(mdn_mode(logit_pi, mu), mu[0])
    assert torch.equal(mdn_mode(torch.tensor([[0.0, 1.0]]), mu[None]), mu[1:])
    # mdn_readout="mean": the mixture's mean, the pi-weighted sum of the component means.
    expected = torch.tensor(pi[0] * mu[0].numpy() + pi[1] * mu[1].numpy(), dtype=mu.dtype)
    assert torch.allclose(mdn_mixture_mean(logit_pi, mu), expected, atol=1e-6)



def test_diagonal_mdn_nll_matches_a_hand_computed_mixture_and_the_isotropic_case():
    logit_pi = torch.tensor([0.3, -0.2])
    mu = torch.tensor([[0.0, 1.0], [2.0, -1.0]])
    sigma = torch.tensor([[0.5, 0.1], [2.0, 0.3]])
    y = torch.tensor([0.4, 0.2])
    pi = np.exp([0.3, -0.2]) / np.exp([0.3, -0.2]).sum()

    def gauss(x, m, s):
        return math.exp(-((x - m) ** 2) / (2 * s * s)) / math.sqrt(2 * math.pi * s * s)

    density = sum(pi[k] * gauss(0.4, mu[k, 0].item(), sigma[k, 0].item()) * gauss(0.2, mu[k, 1].item(), sigma[k, 1].item())
                  for k in range(2))
    assert mdn_nll(logit_pi, mu, sigma, y).item() == pytest.approx(-math.log(density), rel=1e-5)
    same = torch.tensor([0.5, 2.0])
    assert mdn_nll(logit_pi, mu, same[:, None].expand(2, 2), y).item() == pytest.approx(mdn_nll(logit_pi, mu, same, y).item())


def test_motor_mdn_gives_one_sigma_per_output_when_diagonal():
    x = torch.randn(3, 4, 10)
    logit_pi, mu, sigma, _ = MotorMDN(10, 16, 5, 7, diagonal=True)(x)
    assert logit_pi.shape == (3, 4, 5) and mu.shape == (3, 4, 5, 7) and sigma.shape == (3, 4, 5, 7)
    assert MotorMDN(10, 16, 5, 7)(x)[2].shape == (3, 4, 5)
    assert (sigma > 0).all()

def test_attention_threshold_zeroes_everything_at_or_below_t():
    p = torch.tensor([[[[0.1, 0.5, 0.49], [0.51, 0.75, 1.0]]]])
    out = threshold_attention(p, 0.5)
    assert torch.equal(out[p <= 0.5], torch.zeros(3))
    assert (out[p > 0.5] > 0).all() and torch.allclose(out[p > 0.5], (p[p > 0.5] - 0.5) / 0.5)


def test_sentence_resolves_to_the_target_class_and_its_box():
    objects = SCENE.expand(2, 6, 5)
    ids = target_class_ids(["pick the red cup", "lift up the blue cup"], objects)
    assert ids.tolist() == [21, 23]
    assert task_one_hot(ids).argmax(1).tolist() == [20, 22]
    shapes, colours = object_labels(ids)
    assert shapes.tolist() == [N_SHAPES - 1] * 2 and colours.tolist() == [1, 3]  # cup; red, blue
    hidden = SCENE.clone()
    hidden[0] = 0  # the red cup under the gripper: resolved against the catalog
    assert target_class_ids(["pick the red cup"], hidden[None]).tolist() == [21]
    mask = target_box_masks(objects, ids, 10, 10)
    assert mask[0, 0, 1:3, 1:3].all() and mask[0].sum() == 4 and mask[1, 0, 1:3, 7:9].all() and mask[1].sum() == 4
    assert target_class_ids(["pour a little into the bowl"], objects[:1]).tolist() == [3]  # small green round
    with pytest.raises(ValueError, match="cannot find the target of task 'pour a little into the red bowl'"):
        target_class_ids(["pour a little into the red bowl"], objects[:1])  # no red bowl; 2 in the catalog


# ---------------------------------------------------------------------------------------- training


@pytest.mark.parametrize("policy_type", TYPES)
def test_image_size_resizes_the_frames_for_the_networks_in_training_and_at_inference(policy_type):
    policy = make_policy(policy_type, image_size=16)  # the dataset's frames are 32x32
    assert policy.config.image_shape == (3, 16, 16)
    policy.train()
    loss, _ = policy.forward(training_batch())
    loss.backward()
    assert np.isfinite(loss.item())
    policy.eval()
    policy.reset()
    assert policy.select_action(observation()).shape == (1, 7)
    with pytest.raises(ValueError, match="image_size must be a multiple of 16"):
        make_policy(policy_type, image_size=24)


@pytest.mark.parametrize("policy_type", [*TYPES, "tfa_learned"])
def test_forward_steps_the_private_discriminator_and_leaves_the_rest_to_lerobot(policy_type):
    learned = policy_type == "tfa_learned"
    policy = make_policy("tfa" if learned else policy_type, **({"teacher": "learned"} if learned else {}))
    policy.train()
    optim_ids = {id(p) for p in policy.get_optim_params()}
    assert not optim_ids & {id(p) for p in policy.discriminator.parameters()}
    assert optim_ids | {id(p) for p in policy.discriminator.parameters()} == {id(p) for p in policy.parameters()}
    before = [p.detach().clone() for p in policy.discriminator.parameters()]
    loss, metrics = policy.forward(training_batch())
    assert any(not torch.equal(b, p) for b, p in zip(before, policy.discriminator.parameters(), strict=True))
    loss.backward()
    assert all(p.grad is None for p in policy.discriminator.parameters())  # lerobot's clip/step never see D
    assert policy.encoder.mu.weight.grad is not None and policy.motor.head.weight.grad is not None
    assert policy.generator.project[0].weight.grad.abs().sum() > 0
    assert metrics["discriminator_loss"] > 0 and np.isfinite(loss.item())
    if learned:
        assert "teacher_class" in metrics and policy.teacher.w_p.weight.grad is not None
    if policy_type == "asor_ea":
        assert {"attention_l1", "attention_class", "attention_similarity"} <= set(metrics)


@pytest.mark.parametrize("policy_type", list(TYPES))
def test_motor_latent_mean_trains_the_motor_on_mu_and_sample_on_a_fresh_draw(policy_type):
    """With "mean" the motor's NLL of a batch is the same in every training forward (no draw enters
    it); with "sample" (the authors') every forward draws another z, so it changes."""
    nll = {}
    for motor_latent in ("mean", "sample"):
        policy = make_policy(policy_type, motor_latent=motor_latent)
        policy.train()
        batch = training_batch()
        nll[motor_latent] = [policy.forward(batch)[1]["motor_nll"] for _ in range(2)]
    assert nll["mean"][0] == pytest.approx(nll["mean"][1], rel=1e-6)
    assert nll["sample"][0] != pytest.approx(nll["sample"][1], rel=1e-6)
    with pytest.raises(ValueError, match="motor_latent"):
        make_policy(policy_type, motor_latent="median")
    with pytest.raises(ValueError, match="mdn_readout"):
        make_policy(policy_type, mdn_readout="median")


@pytest.mark.parametrize("policy_type", list(TYPES))
def test_motor_keypoints_give_the_motor_where_things_are_and_train_through_its_loss(policy_type):
    """``motor_keypoints`` K: the motor reads 2K soft arg-max coordinates beside z; they move with what
    the frame shows, and the motor's NLL trains the maps that make them."""
    plain, policy = make_policy(policy_type), make_policy(policy_type, motor_keypoints=3)
    assert policy.motor.norms[0].normalized_shape[0] == plain.motor.norms[0].normalized_shape[0] + 6
    policy.train()
    assert np.isfinite(policy.forward(training_batch())[0].item())
    policy.zero_grad()
    policy._motor_loss(*_motor_loss_inputs(policy)).backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in policy.encoder.keypoints.parameters())
    policy.eval()
    frames = torch.full((2, 3, 32, 32), 0.3)
    paint(frames[0], CORNERS[0], RED)
    paint(frames[1], CORNERS[3], RED)
    task = task_one_hot(torch.tensor([1, 1]))
    with torch.no_grad():
        keypoints = policy.encode(frames, task)[2]
    assert keypoints.shape == (2, 6) and bool((keypoints.abs() <= 1).all())
    assert not torch.allclose(keypoints[0], keypoints[1], atol=1e-3)
    with pytest.raises(ValueError, match="motor_keypoints"):
        make_policy(policy_type, motor_keypoints=-1)


@pytest.mark.parametrize("policy_type", ["tfa", "asor_ia"])
def test_film_keypoints_follow_the_task_and_task_blind_ones_do_not(policy_type):
    """The task's constant maps cancel in the soft arg-max: without FiLM the keypoints of one frame are
    the same whatever the task; with ``motor_keypoints_film`` (identity at the start) they come to
    depend on it, and the motor's NLL trains the FiLM weights."""
    frames = torch.rand(2, 3, 32, 32, generator=torch.Generator().manual_seed(0))[:1].expand(2, -1, -1, -1)
    tasks = task_one_hot(torch.tensor([1, 5]))
    for film in (False, True):
        policy = make_policy(policy_type, motor_keypoints=3, motor_keypoints_film=film)
        policy.eval()
        if film:
            with torch.no_grad():
                start = policy.encode(frames, tasks)[2]
                assert torch.allclose(start[0], start[1], atol=1e-6)  # identity at the start
                policy.encoder.keypoint_film.weight.normal_(0.0, 1.0)
        with torch.no_grad():
            keypoints = policy.encode(frames, tasks)[2]
        assert torch.allclose(keypoints[0], keypoints[1], atol=1e-5) is not film
    policy.train()
    policy.zero_grad()
    policy._motor_loss(*_motor_loss_inputs(policy)).backward()
    assert policy.encoder.keypoint_film.weight.grad.abs().sum() > 0
    with pytest.raises(ValueError, match="motor_keypoints_film"):
        make_policy(policy_type, motor_keypoints_film=True)  # no keypoints to scale


@pytest.mark.parametrize("policy_type", ["vaegan_mdn", "asor_ea"])  # ASOR-EA's E sees the attended frame alone
def test_film_keypoints_need_a_task_conditioned_encoder(policy_type):
    with pytest.raises(ValueError, match="task-conditioned encoder"):
        make_policy(policy_type, motor_keypoints=3, motor_keypoints_film=True)


def _motor_loss_inputs(policy):
    """(motor latents, task one-hot, batch, steps) of ``training_batch()``: the motor loss alone."""
    batch = training_batch()
    class_ids, task = policy._task(batch)
    steps = policy._sequence_length(batch)
    frames = policy._network_frames(batch[CAM])
    encoded = sample_and_prior(*policy.encode(frames, task.repeat_interleave(steps, 0)), "mean")
    return [encoded.motor], task, batch, steps


def _ddp_discriminator_rank(rank: int, world: int, init_file: str, out: str) -> None:
    """One process of a 2-process gloo run: lerobot's DDP wrapping (find_unused_parameters), one training
    forward + backward on this rank's own batch; rank 0 saves every rank's D parameters and G gradients."""
    torch.set_num_threads(1)
    # a hung peer fails the test in 2 minutes rather than at pytest's timeout
    torch.distributed.init_process_group("gloo", init_method=f"file://{init_file}", rank=rank, world_size=world,
                                         timeout=datetime.timedelta(seconds=120))
    policy = make_policy("vaegan_mdn")
    policy.train()
    before = torch.cat([p.detach().reshape(-1) for p in policy.discriminator.parameters()])
    with torch.no_grad():  # each process's D starts different (lerobot seeds each process apart)
        for p in policy.discriminator.parameters():
            p.add_(0.1 * rank)
    model = torch.nn.parallel.DistributedDataParallel(policy, find_unused_parameters=True)
    loss, _ = model(training_batch(seed=rank))
    loss.backward()
    d_params = torch.cat([p.detach().reshape(-1) for p in policy.discriminator.parameters()])
    g_grads = torch.cat([p.grad.reshape(-1) for p in policy.generator.parameters() if p.grad is not None])
    gathered = [[torch.zeros_like(t) for _ in range(world)] for t in (d_params, g_grads)]
    torch.distributed.all_gather(gathered[0], d_params)
    torch.distributed.all_gather(gathered[1], g_grads)
    if rank == 0:
        torch.save({"before": before, "d": gathered[0], "g": gathered[1]}, out)
    torch.distributed.barrier()  # neither rank leaves (and tears down the file store) before the other is done
    torch.distributed.destroy_process_group()


def test_the_discriminator_stays_the_same_in_every_process_of_a_ddp_run(tmp_path, monkeypatch):
    """Under accelerate (DDP), D stays out of DDP, starts from the main process's D and averages its
    gradients over the processes at each of its steps inside forward."""
    monkeypatch.setenv("GLOO_SOCKET_IFNAME", "lo")  # both ranks on the loopback, whatever the hostname resolves to
    out = tmp_path / "ranks.pt"
    ranks = torch.multiprocessing.spawn(_ddp_discriminator_rank, args=(2, str(tmp_path / "init"), str(out)), nprocs=2,
                                        join=False)
    deadline = time.monotonic() + 90  # both ranks take ~10 s
    while not ranks.join(timeout=5) and time.monotonic() < deadline:  # a rank that raised fails the test here
        pass
    for process in ranks.processes:  # a rank left at gloo's teardown on a loaded 2-core machine (seen in -n 2 runs)
        if process.is_alive():
            process.terminate()
    saved = torch.load(out)  # what rank 0 gathered after both ranks' steps: missing if either never got there
    assert not torch.equal(saved["before"], saved["d"][0])  # D stepped
    torch.testing.assert_close(saved["d"][0], saved["d"][1])  # and is the same in both processes
    torch.testing.assert_close(saved["g"][0], saved["g"][1])  # DDP averaged the generator's gradients


def test_tfa_generator_learns_the_box_teachers_masked_frame():
    policy = make_policy("tfa")
    policy.train()
    optimizer = torch.optim.Adam(policy.get_optim_params(), lr=3e-3)
    batch = training_batch(batch=2, steps=1)
    first = None
    for _ in range(40):
        loss, metrics = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        first = metrics["reconstruction"] if first is None else first
    assert metrics["reconstruction"] < 0.7 * first


# ---------------------------------------------------------------------------------------- attention

RED, BLUE, GREEN = (0.9, 0.1, 0.1), (0.1, 0.2, 0.9), (0.1, 0.8, 0.1)
CORNERS = [(2, 2), (2, 22), (22, 2), (22, 22)]


def paint(image, corner, colour):
    y, x = corner
    image[:, y : y + 8, x : x + 8] = torch.tensor(colour)[:, None, None]


def toy_streams(n: int, g: torch.Generator):
    """O_EA (a grey "robot" bar + the target cup) and O_EAC (+ the other cup and a green square)."""
    ea, eac, ids = torch.zeros(n, 3, 32, 32), torch.zeros(n, 3, 32, 32), []
    for i in range(n):
        red = bool(torch.randint(0, 2, (1,), generator=g))
        target, other, green = (CORNERS[s] for s in torch.randperm(4, generator=g)[:3].tolist())
        for image in (ea[i], eac[i]):
            image[:, 14:18, 8:24] = 0.5
            paint(image, target, RED if red else BLUE)
        paint(eac[i], other, BLUE if red else RED)
        paint(eac[i], green, GREEN)
        ids.append(21 if red else 23)
    return ea, eac, torch.tensor(ids)


def test_trained_attention_follows_the_task_and_ignores_clutter():
    """ASOR-EA's attention trained on its own losses (L_A = L1 + classification, and the attended-view
    similarity of O_EA vs O_EAC) for 300 steps on a toy case: clutter leaves the attended image unchanged
    and the map moves with the task."""
    torch.manual_seed(0)
    attention = TaskAttention(3, (8, 16), N_CLASSES, 16, 8, 0.5, N_SHAPES, N_COLOURS)
    optimizer = torch.optim.Adam(attention.parameters(), lr=3e-3)
    g = torch.Generator().manual_seed(0)
    for _ in range(300):
        ea, eac, ids = toy_streams(16, g)
        task, labels = task_one_hot(ids), object_labels(ids)
        (a_ea, *logits_ea), (a_eac, *logits_eac) = attention(ea, task), attention(eac, task)
        m_ea, m_eac = apply_attention(ea, a_ea), apply_attention(eac, a_eac)
        loss = (class_loss(logits_ea, labels) + class_loss(logits_eac, labels) + 2 * (a_ea.mean() + a_eac.mean())
                + 10 * F.mse_loss(m_eac, m_ea))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    attention.eval()
    with torch.no_grad():
        ea, eac, ids = toy_streams(64, torch.Generator().manual_seed(1))
        task = task_one_hot(ids)
        attended_change = (apply_attention(ea, attention(ea, task)[0]) - apply_attention(eac, attention(eac, task)[0]))
        assert attended_change.abs().mean() < 0.2 * (ea - eac).abs().mean()
        # Both cups in one frame: the red task attends the red cup more, the blue task the blue one.
        right = 0
        for _ in range(16):
            red_at, blue_at = (CORNERS[s] for s in torch.randperm(4, generator=g)[:2].tolist())
            image = torch.zeros(1, 3, 32, 32)
            image[:, :, 14:18, 8:24] = 0.5
            paint(image[0], red_at, RED)
            paint(image[0], blue_at, BLUE)
            maps = {cid: attention(image, task_one_hot(torch.tensor([cid])))[0] for cid in (21, 23)}
            assert not torch.equal(maps[21], maps[23])
            for cid, mine, other in ((21, red_at, blue_at), (23, blue_at, red_at)):
                masked = apply_attention(image, maps[cid])[0]
                right += int(masked[:, mine[0] : mine[0] + 8, mine[1] : mine[1] + 8].sum()
                             > masked[:, other[0] : other[0] + 8, other[1] : other[1] + 8].sum())
        assert right >= 0.9 * 32


def test_asor_ea_encoder_sees_only_the_masked_frame(monkeypatch):
    policy = make_policy("asor_ea")
    policy.eval()
    left_open = torch.zeros(1, 1, 8, 8)
    left_open[..., :3] = 1.0  # cells 0-2 of 8 (bilinear: pixels 0-9 lit, 14+ exactly 0)
    logits = (torch.zeros(1, N_SHAPES), torch.zeros(1, N_COLOURS))
    monkeypatch.setattr(policy.attention, "forward", lambda image, task: (left_open, *logits))
    image, task = observation()[CAM], task_one_hot(torch.tensor([21]))
    right_changed, left_changed = image.clone(), image.clone()
    right_changed[..., 16:] = 1 - right_changed[..., 16:]
    left_changed[..., :8] = 1 - left_changed[..., :8]
    with torch.no_grad():
        z = policy.encode(image, task)[0]
        assert torch.equal(policy.encode(right_changed, task)[0], z)
        assert not torch.allclose(policy.encode(left_changed, task)[0], z)


# ---------------------------------------------------------------------------------------- inference


@pytest.mark.parametrize("policy_type", list(TYPES))
def test_changing_only_the_sentence_changes_the_action(policy_type):
    policy = make_policy(policy_type)
    policy.eval()
    red = policy.select_action(observation("pick the red cup", batch=2))
    policy.reset()
    blue = policy.select_action(observation("pick the blue cup", batch=2))
    policy.reset()
    again = policy.select_action(observation("pick the red cup", batch=2))
    assert red.shape == (2, 7) and not torch.allclose(red, blue) and torch.equal(red, again)
    policy.reset()
    assert policy.predict_action_chunk(observation()).shape == (1, 1, 7)


def test_inference_keeps_the_target_while_it_is_hidden_and_resets_the_memory():
    policy = make_policy("vaegan_mdn", inference_memory="carry", memory_reset_every=2)
    policy.eval()
    obs = observation("pick the red cup")
    first = policy.select_action(obs)
    hidden = {**obs, OBJECTS: torch.zeros(1, 30)}
    second = policy.select_action(hidden)  # no detections at all: the episode's target is kept
    third = policy.select_action(obs)  # memory reset at step 2: same as the first step
    assert torch.equal(first, third) and not torch.equal(first, second)


@pytest.mark.parametrize("inference_memory", ["window", "carry"])
def test_window_inference_forgets_what_came_before_the_training_window(inference_memory):
    # two episodes that differ only before their last sequence_length frames: a window policy then
    # acts alike (training unrolls the LSTM over that many frames from zero); a carrying one does not
    policies = [make_policy("vaegan_mdn", sequence_length=3, inference_memory=inference_memory).eval() for _ in range(2)]
    for policy, seeds in zip(policies, ((1, 2), (3, 4)), strict=True):
        for seed in seeds:
            policy.select_action(observation(seed=seed))
    tails = [[policy.select_action(observation(seed=seed)) for seed in (5, 6, 7)] for policy in policies]
    assert torch.equal(tails[0][-1], tails[1][-1]) == (inference_memory == "window")
    assert not torch.equal(tails[0][0], tails[1][0])


@pytest.mark.parametrize("mdn_readout", ["mode", "mean"])
def test_window_inference_pads_the_episode_start_with_its_first_frame_as_lerobot_does(mdn_readout):
    policy = make_policy("vaegan_mdn", sequence_length=3, inference_memory="window", mdn_readout=mdn_readout).eval()
    obs = observation()
    first = policy.select_action(obs)
    with torch.no_grad():  # the unroll training makes on a window at the episode's first frame
        task = policy._inference_task(obs)
        mu, _, _ = policy.encode(policy._network_frames(obs[CAM]), task)
        z, state = mu[:, None].expand(-1, 3, -1), obs[OBS_STATE][:, None].expand(-1, 3, -1)
        logit_pi, means, _, _ = policy.motor(policy._motor_inputs(z, task, state))
        readouts = {r: f(logit_pi[:, -1], policy._command_means(means, state)[:, -1])
                    for r, f in (("mode", mdn_mode), ("mean", mdn_mixture_mean))}
    assert not torch.allclose(readouts["mode"], readouts["mean"], atol=1e-4)  # the two readouts tell apart here
    assert torch.allclose(first, readouts[mdn_readout], atol=1e-6)


@pytest.mark.parametrize("policy_type", list(TYPES))
def test_save_pretrained_round_trip_gives_identical_actions(policy_type, tmp_path):
    policy = make_policy(policy_type)
    policy.eval()
    policy.save_pretrained(tmp_path)
    loaded = TYPES[policy_type][1].from_pretrained(tmp_path)
    assert type(loaded.config) is type(policy.config) and loaded.config.widths == policy.config.widths
    obs = observation(batch=2)
    for _ in range(3):
        assert torch.equal(policy.select_action(obs), loaded.select_action(obs))


# ---------------------------------------------------------------------------------------- contract


@pytest.mark.parametrize("policy_type", list(TYPES))
def test_names_plugin_and_eval_time_processors(policy_type):
    import importlib

    from lerobot.configs import PreTrainedConfig
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.factory import get_policy_class
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    module = importlib.import_module(f"lerobot_lang.policies.{policy_type}")
    config_cls, policy_cls = TYPES[policy_type]
    assert policy_type in PreTrainedConfig.get_known_choices()
    assert PreTrainedConfig.get_choice_class(policy_type) is config_cls and config_cls.__name__.endswith("Config")
    assert get_policy_class(policy_type) is policy_cls and policy_cls.name == policy_type
    assert getattr(module, f"make_{policy_type}_pre_post_processors")
    config = make_policy(policy_type).config
    stats = {OBS_STATE: {"min": np.full(7, -2.0), "max": np.full(7, 2.0)},
             ACTION: {"min": np.full(7, -2.0), "max": np.full(7, 2.0)}}
    pre, post = make_pre_post_processors(config, dataset_stats=stats)
    eval_obs = {CAM: torch.rand(3, 32, 32), OBS_STATE: torch.ones(7), OBJECTS: SCENE.reshape(-1), "task": "pick the red cup"}
    out = pre(eval_obs)  # the env's keys only: no training streams needed
    assert torch.allclose(out[OBS_STATE], torch.full((1, 7), 0.5)) and torch.equal(out[OBJECTS], SCENE.reshape(-1))
    assert torch.equal(out[CAM], eval_obs[CAM][None]) and out["task"] == ["pick the red cup"]
    policy = make_policy(policy_type)
    policy.eval()
    assert policy.select_action(out).shape == (1, 7)  # lerobot leaves a single (30,) detection vector unbatched
    assert torch.allclose(post(torch.zeros(1, 7)), torch.zeros(1, 7))


def test_asor_types_say_which_training_stream_is_missing():
    plain = {k: v for k, v in FEATURES.items() if not k.endswith("_asor_e")}
    AsorIAConfig(input_features=dict(plain), output_features=dict(ACTIONS), device="cpu").validate_features()
    with pytest.raises(ValueError, match="observation.images.top_asor_e "):
        AsorEAConfig(input_features=dict(plain), output_features=dict(ACTIONS), device="cpu").validate_features()


# ---------------------------------------------------------------------------------------- lerobot scripts


@pytest.fixture(scope="module")
def asor_dataset(tmp_path_factory) -> Path:
    """2 tiny episodes with the camera, the four ASOR streams, state, detections and pick sentences."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path_factory.mktemp("vaegan") / "asor_pick"
    image = {"dtype": "image", "shape": (32, 32, 3), "names": ["height", "width", "channels"]}
    features = {
        OBS_STATE: {"dtype": "float32", "shape": (7,), "names": [f"j{i}" for i in range(7)]},
        OBJECTS: {"dtype": "float32", "shape": (30,), "names": None},
        ACTION: {"dtype": "float32", "shape": (7,), "names": [f"j{i}" for i in range(7)]},
        **{CAM + s: image for s in ("", *STREAMS)},
        "observation.asor_target": {"dtype": "int64", "shape": (2,), "names": ["object", "colour"]},
    }
    dataset = LeRobotDataset.create(repo_id="local/asor_pick", fps=20, features=features, root=root, use_videos=False)
    rng = np.random.default_rng(0)
    for episode, task in enumerate(["pick the red cup", "pick up the blue cup"]):
        for t in range(8):
            frame = {key: rng.integers(0, 256, (32, 32, 3), dtype=np.uint8) for key in (CAM + s for s in ("", *STREAMS))}
            frame.update({OBS_STATE: np.full(7, 0.1 * t, np.float32), ACTION: np.full(7, 0.1 * (t + 1), np.float32),
                          OBJECTS: SCENE.numpy().reshape(-1), "observation.asor_target": np.array([4, 1 + 2 * episode]), "task": task})
            dataset.add_frame(frame)
        dataset.save_episode()
    dataset.finalize()
    return root


# lerobot's console scripts are ``lerobot-train = lerobot.scripts.lerobot_train:main`` and
# ``lerobot-eval = lerobot.scripts.lerobot_eval:main``; the test calls those same entry points with
# each command line in ONE subprocess, so lerobot, torch and MuJoCo are imported once, not 8 times
# (~25 s each on a loaded 2-core machine).
SCRIPTS = """
import json, sys
from lerobot.scripts import lerobot_eval, lerobot_train
for script, *argv in json.loads(sys.argv[1]):
    sys.argv = [script, *argv]
    {"lerobot-train": lerobot_train, "lerobot-eval": lerobot_eval}[script].main()
"""


def test_lerobot_train_then_eval_on_lang_tabletop_for_every_type(asor_dataset, tmp_path):
    """Each type: unmodified lerobot-train (2 steps on the ASOR-augmented dataset), then lerobot-eval of
    its checkpoint for one 3-step episode on lang_tabletop, whose observations lack the ASOR streams."""
    tiny = ["--policy.widths=[8,8,16,16]", "--policy.latent_dim=8", "--policy.motor_hidden=16",
            "--policy.mdn_components=3", "--policy.sequence_length=2"]
    commands = []
    for policy_type in TYPES:
        out = tmp_path / policy_type
        grid = ["--policy.attention_grid=8"] if policy_type in ("tfa", "asor_ea") else []
        commands.append(["lerobot-train", "--config_path", f"configs/train/{policy_type}_tabletop_pick.yaml",
                         "--dataset.repo_id=local/asor_pick", f"--dataset.root={asor_dataset}", *tiny, *grid,
                         "--steps=2", "--save_freq=2", "--log_freq=1", "--batch_size=2", f"--output_dir={out / 'train'}"])
        commands.append(["lerobot-eval", f"--policy.path={out / 'train/checkpoints/last/pretrained_model'}",
                         "--env.type=lang_tabletop", "--env.task=pick", "--env.observation_height=32",
                         "--env.observation_width=32", "--env.episode_length=3", "--eval.n_episodes=1",
                         "--eval.batch_size=1", f"--output_dir={out / 'eval'}"])
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run([sys.executable, "-c", SCRIPTS, json.dumps(commands)], capture_output=True, text=True,
                            timeout=600, cwd=REPO, env=env, check=False)
    assert result.returncode == 0, result.stderr[-4000:]
    for policy_type in TYPES:
        saved = json.loads((tmp_path / policy_type / "train/checkpoints/last/pretrained_model/config.json").read_text())
        assert saved["type"] == policy_type and f"{CAM}_asor_eac" in saved["input_features"]
        info = json.loads((tmp_path / policy_type / "eval/eval_info.json").read_text())
        assert info["overall"]["n_episodes"] == 1


def test_residual_means_keep_an_excluded_gripper_absolute():
    state = torch.linspace(-0.6, 0.6, 7)[None, None]
    means = torch.zeros(1, 1, 3, 7)
    unnamed = make_policy("vaegan_mdn")
    assert unnamed.config.residual_action is True  # state and action: the same 7 joints
    assert torch.equal(unnamed._command_means(means, state), state[..., None, :].expand(1, 1, 3, 7))
    names = ["j1", "j2", "j3", "j4", "j5", "j6", "gripper"]
    assert torch.equal(make_policy("vaegan_mdn", action_feature_names=names)._command_means(means, state),
                       unnamed._command_means(means, state))  # nothing excluded by default
    named = make_policy("vaegan_mdn", action_feature_names=names, residual_exclude_joints=["gripper"])
    out = named._command_means(means, state)
    assert torch.equal(out[..., :6], state[..., None, :6].expand(1, 1, 3, 6)) and torch.equal(out[..., 6], torch.zeros(1, 1, 3))


# ---------------------------------------------------------------------------------------- action chunks


@pytest.mark.parametrize("diagonal", [False, True])
def test_mdn_nll_of_the_valid_dims_is_the_density_of_those_dims_alone(diagonal):
    torch.manual_seed(0)
    logit_pi, mu, y = torch.randn(4, 3), torch.randn(4, 3, 6), torch.randn(4, 6)
    sigma = torch.rand(4, 3, 6) + 0.2 if diagonal else torch.rand(4, 3) + 0.2
    keep = torch.tensor([True, False, True, True, False, True])
    kept_sigma = sigma[..., keep] if diagonal else sigma
    expected = mdn_nll(logit_pi, mu[..., keep], kept_sigma, y[..., keep])
    assert torch.allclose(mdn_nll(logit_pi, mu, sigma, y, keep.expand(4, 6)), expected, atol=1e-5)
    assert torch.allclose(mdn_nll(logit_pi, mu, sigma, y, torch.ones(4, 6)), mdn_nll(logit_pi, mu, sigma, y), atol=1e-6)


def chunk_batch(chunk: int, steps: int = 2, seed: int = 0) -> dict:
    batch = training_batch(batch=2, steps=steps, seed=seed)
    g = torch.Generator().manual_seed(seed + 1)
    batch[ACTION] = torch.rand(2, steps + chunk - 1, 7, generator=g)
    batch[f"{ACTION}_is_pad"] = torch.zeros(2, steps + chunk - 1, dtype=torch.bool)
    batch[f"{ACTION}_is_pad"][0, -1] = True  # sample 0's episode ends before its last chunk's last command
    return batch


def test_chunk_training_leaves_out_commands_past_the_episode_end():
    policy = make_policy("vaegan_mdn", sequence_length=2, chunk_size=3).eval()  # eval: no D step inside forward
    assert policy.config.action_delta_indices == [-1, 0, 1, 2]
    batch = chunk_batch(3)

    def motor_nll(b):
        torch.manual_seed(7)
        with torch.no_grad():
            return policy.forward(b)[1]["motor_nll"]

    far = {**batch, ACTION: batch[ACTION].clone()}
    far[ACTION][0, -1] = 1e3
    assert motor_nll(far) == pytest.approx(motor_nll(batch), rel=1e-6)  # the padded command is not in the loss
    near = {**batch, ACTION: batch[ACTION].clone()}
    near[ACTION][1, -1] += 0.5
    assert motor_nll(near) != pytest.approx(motor_nll(batch), rel=1e-6)  # sample 1's last command is


@pytest.mark.parametrize("n_action_steps", [1, 3])
def test_chunked_inference_runs_a_chunks_commands_in_turn_while_the_lstm_reads_every_frame(n_action_steps):
    policy = make_policy("vaegan_mdn", chunk_size=3, n_action_steps=n_action_steps).eval()
    reference = make_policy("vaegan_mdn", chunk_size=3).eval()
    frames = [observation(seed=seed) for seed in range(4)]
    commands = [policy.select_action(obs) for obs in frames]
    chunks = [reference.predict_action_chunk(obs) for obs in frames]
    assert chunks[0].shape == (1, 3, 7)
    expected = [chunks[0][:, 0], chunks[0][:, 1], chunks[0][:, 2], chunks[3][:, 0]] if n_action_steps == 3 else \
        [chunk[:, 0] for chunk in chunks]
    for command, want in zip(commands, expected, strict=True):
        assert torch.allclose(command, want, atol=1e-6)


@pytest.mark.parametrize("policy_type", ["vaegan_mdn", "tfa", "tfa_learned", "asor_ia", "asor_ea"])
def test_visual_loss_frames_feeds_g_and_d_the_windows_last_frames_and_the_motor_every_frame(policy_type):
    learned = policy_type == "tfa_learned"
    extra = {"teacher": "learned"} if learned else {}
    seen = {}

    def rows_into(name):
        def hook(module, inputs):
            seen.setdefault(name, set()).add(inputs[0].shape[0])
        return hook

    for keep, generator_rows in ((None, 6), (1, 2)):  # 2 windows of 3 frames
        policy = make_policy("tfa" if learned else policy_type, sequence_length=3, visual_loss_frames=keep, **extra)
        policy.train()
        seen.clear()
        policy.generator.register_forward_pre_hook(rows_into("generator"))
        policy.discriminator.register_forward_pre_hook(rows_into("discriminator"))
        policy.motor.register_forward_pre_hook(lambda module, inputs: seen.setdefault("motor_steps", set()).add(inputs[0].shape[1]))
        loss, metrics = policy.forward(training_batch(steps=3))
        loss.backward()
        assert np.isfinite(loss.item()) and metrics["discriminator_loss"] > 0
        # G decodes each generated stream's selected frames (the ASOR types' streams in one call) and a
        # noise batch of as many for D
        assert min(seen["generator"]) == generator_rows and all(n % generator_rows == 0 for n in seen["generator"])
        assert all(n % generator_rows == 0 for n in seen["discriminator"]) and seen["motor_steps"] == {3}
    with pytest.raises(ValueError, match="visual_loss_frames must be None or 1..sequence_length"):
        make_policy(policy_type if not learned else "tfa", sequence_length=3, visual_loss_frames=4)


def test_a_window_whose_target_cannot_be_found_is_replaced_by_one_that_can():
    """A DAgger rollout can lose the target from every frame of a window ("the stein" among three
    cups, none detected): training takes another window of the batch instead of stopping."""
    policy = make_policy("vaegan_mdn", sequence_length=2)
    policy.train()
    batch = training_batch(batch=2, steps=2)
    batch["task"] = ["pick the red cup", "pick up the cup"]
    batch[OBJECTS][1] = 0.0  # nothing detected in the second window: the catalog has three cups
    kept = policy._resolvable_windows(batch)
    for key, value in kept.items():
        if isinstance(value, torch.Tensor):
            assert torch.equal(value[1], batch[key][0]) and torch.equal(value[0], batch[key][0]), key
    assert kept["task"] == ["pick the red cup", "pick the red cup"]
    loss, _ = policy.forward(batch)
    assert np.isfinite(loss.item())
    batch["task"] = ["pick up the cup", "pick up the cup"]
    batch[OBJECTS][0] = 0.0
    with pytest.raises(ValueError, match="cannot find the target of task 'pick up the cup'"):
        policy.forward(batch)


def test_in_one_pass_gives_each_stream_what_its_own_call_gives():
    """The ASOR types run every stream through E, G and the attention in one call (issue 15's step cost)."""
    torch.manual_seed(0)
    encoder = ConvEncoder((3, 16, 16), (4, 8, 8, 8), latent_dim=5, task_dim=3).eval()  # BatchNorm on running stats
    images = [torch.rand(n, 3, 16, 16) for n in (6, 2, 2)]
    tasks = [torch.rand(n, 3) for n in (6, 2, 2)]
    together = in_one_pass(encoder, images, tasks)
    assert [tuple(o.shape[0] for o in outputs) for outputs in together] == [(6, 6, 6), (2, 2, 2), (2, 2, 2)]
    for (mu, log_sigma, _), image, task in zip(together, images, tasks, strict=True):
        alone = encoder(image, task)
        torch.testing.assert_close(mu, alone[0], rtol=1e-5, atol=1e-5)
        torch.testing.assert_close(log_sigma, alone[1], rtol=1e-5, atol=1e-5)
    generator = Generator((3, 16, 16), (4, 8, 8, 8), latent_dim=5, n_images=2).eval()
    latents = [torch.randn(n, 5) for n in (3, 1)]
    for outputs, z in zip(in_one_pass(generator, latents), latents, strict=True):
        assert len(outputs) == 2 and all(torch.allclose(a, b, atol=1e-6) for a, b in zip(outputs, generator(z), strict=True))
