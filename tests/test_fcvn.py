"""FCVN (``--policy.type=fcvn``): Fig. 7 / Fig. 8 layer sizes, the t-1 frame across select_action
calls, conditioning, LP attention reuse, save/load, and the loop through lerobot-train / lerobot-eval."""

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE

from dataset_builders.sim import build_sim
from lerobot_lang.policies.common.constants import OBS_OBJECTS
from lerobot_lang.policies.common.lp_network import (
    LanguagePoliciesModel,
    LPNetworkConfig,
)
from lerobot_lang.policies.fcvn import FCVNConfig, FCVNPolicy
from lerobot_lang.policies.languagepolicies import (
    LanguagePoliciesConfig,
    LanguagePoliciesPolicy,
)

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
CAMERA = "observation.images.top"
FEATURES = {
    OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(7,)),
    OBS_OBJECTS: PolicyFeature(type=FeatureType.STATE, shape=(30,)),  # 6 detection rows of 5, flat
    CAMERA: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 32, 32)),
}
ACTIONS = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
SCENE = torch.tensor([[21, 0.4, 0.1, 0.5, 0.2], [23, 0.4, 0.7, 0.5, 0.8], [2, 0.7, 0.4, 0.9, 0.6]] + [[0] * 5] * 3,
                     dtype=torch.float32)
TINY = {"image_size": 32, "head_dims": [8]}


def make_config(**overrides) -> FCVNConfig:
    return FCVNConfig(input_features=dict(FEATURES), output_features=dict(ACTIONS), device="cpu", **overrides)


def make_policy(dataset_meta=None, **overrides) -> FCVNPolicy:
    torch.manual_seed(0)
    tiny = {**TINY, "image_dims": [16, 44] if overrides.get("conditioning", "attention") == "attention" else [16]}
    return FCVNPolicy(make_config(**{**tiny, **overrides}), dataset_meta=dataset_meta).eval()


def observation(image: torch.Tensor, task="pick the red cup", batch=1) -> dict:
    return {CAMERA: image.expand(batch, 3, 32, 32).clone(), OBS_STATE: torch.linspace(-0.5, 0.5, 7).expand(batch, 7).clone(),
            OBS_OBJECTS: SCENE.reshape(-1).expand(batch, 30).clone(), "task": [task] * batch}


def frames(n: int) -> list[torch.Tensor]:
    generator = torch.Generator().manual_seed(1)
    return [torch.rand(1, 3, 32, 32, generator=generator) for _ in range(n)]


def linear_shapes(module: torch.nn.Module) -> list[tuple[int, int]]:
    return [(m.in_features, m.out_features) for m in module.modules() if isinstance(m, torch.nn.Linear)]


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One intra-op thread: on a shared 2-core machine torch's thread pool mostly spins (20x the CPU time)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fcvn") / "pick"
    build_sim("pick", 2, 0, out, camera_size=(32, 32))
    return out


def fit(policy: FCVNPolicy, batch: dict, steps: int) -> tuple[list[float], dict]:
    """``steps`` Adam steps on one batch: the losses, and the last step's info."""
    optimizer = torch.optim.Adam(policy.get_optim_params(), lr=1e-3)
    losses = []
    for _ in range(steps):
        loss, info = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    return losses, info


def dataset_meta(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    return LeRobotDatasetMetadata(f"local/{root.name}", root=root)


# ---------------------------------------------------------------------------------------- paper sizes


def test_fig7_attention_variant_has_the_paper_layers():
    policy = FCVNPolicy(make_config(conditioning="attention"))
    model = policy.model
    # Fig. 7: linear1..4 = 1024->512->256->128->44, linear5 = 88->32, linear = 32->7.
    assert linear_shapes(model.image_mlp) == [(1024, 512), (512, 256), (256, 128), (128, 44)]
    assert linear_shapes(model.head) + linear_shapes(model.out) == [(88, 32), (32, 7)]
    assert [type(m) for m in model.head] == [torch.nn.Linear]  # h_t = linear5(.) without ReLU, as Fig. 7
    assert isinstance(model.lp, LanguagePoliciesModel) and policy.config.attention_dim == 44
    assert policy.config.image_size == 128 and make_config(image_size=224).image_size == 224
    with torch.no_grad():
        assert model.trunk(torch.rand(1, 3, 224, 224)).shape == (1, 512)  # ResNet-18's global feature


def test_fig8_baseline1_has_the_paper_layers_with_a_64d_language_dense():
    model = FCVNPolicy(make_config(conditioning="language")).model
    # Fig. 8: 1024->512->300, [300 ; language] -> 128 -> 64 -> 32 -> 7; §4.4: sentence -> dense 64.
    assert linear_shapes(model.image_mlp) == [(1024, 512), (512, 300)]
    assert linear_shapes(model.language_dense) == [(384, 64)]  # MiniLM's 384-d words for GloVe's 300
    assert linear_shapes(model.head) + linear_shapes(model.out) == [(364, 128), (128, 64), (64, 32), (32, 7)]
    assert isinstance(model.head[-1], torch.nn.Linear)  # no ReLU between linear5 and the output
    assert not hasattr(model, "lp")


def test_lp_network_takes_languagepolicies_defaults_for_what_fcvn_does_not_set():
    lp = LanguagePoliciesConfig(input_features={k: FEATURES[k] for k in (OBS_STATE, OBS_OBJECTS)},
                                output_features=dict(ACTIONS), device="cpu")
    network = LPNetworkConfig(state_dim=7)
    for name in (f.name for f in dataclasses.fields(LPNetworkConfig)):
        assert getattr(network, name) == getattr(lp, name), name
    assert network.context_dim == lp.context_dim == 44
    with pytest.raises(ValueError, match="glove_path"):
        LPNetworkConfig(state_dim=7, text_encoder="glove")


def test_attention_width_must_match_the_44d_vector():
    with pytest.raises(ValueError, match="44"):
        FCVNPolicy(make_config(conditioning="attention", image_dims=[16, 32]))


# ---------------------------------------------------------------------------------------- inference


@pytest.mark.parametrize("conditioning", ["language", "attention"])
def test_previous_frame_is_kept_across_calls_and_reset_forgets_it(conditioning):
    policy = make_policy(conditioning=conditioning)
    a, b, c = frames(3)
    with torch.no_grad():
        feature = {name: policy.model.trunk(x) for name, x in (("a", a), ("b", b), ("c", c))}
        condition, _ = policy._first_frame_condition(observation(a), 1)

        def expected(previous, current):
            return policy.model.act(feature[previous], feature[current], condition)[:, 0]

    first = policy.select_action(observation(a))
    assert torch.allclose(first, expected("a", "a"), atol=1e-6)  # step 0 pairs frame 0 with itself
    assert torch.allclose(policy.select_action(observation(b)), expected("a", "b"), atol=1e-6)
    assert torch.allclose(policy.select_action(observation(c)), expected("b", "c"), atol=1e-6)
    policy.reset()
    assert torch.allclose(policy.select_action(observation(c)), expected("c", "c"), atol=1e-6)



@pytest.mark.parametrize("conditioning", ["language", "attention"])
def test_residual_action_adds_the_output_to_the_current_joints(conditioning):
    absolute, residual = make_policy(conditioning=conditioning), make_policy(conditioning=conditioning, residual_action=True)
    image, = frames(1)
    obs = observation(image)
    assert torch.allclose(residual.select_action(obs), absolute.select_action(obs) + obs[OBS_STATE], atol=1e-6)
    with pytest.raises(ValueError, match="residual_action=true"):
        make_policy(conditioning=conditioning, residual_action=True, shared_state_action_range=False)
    # with the dataset's names (lerobot's make_policy fills them) an excluded gripper stays absolute, as
    # lerobot's relative actions keep it (relative_exclude_joints)
    names = ["j1", "j2", "j3", "j4", "j5", "j6", "gripper"]
    named = make_policy(conditioning=conditioning, residual_action=True, action_feature_names=names,
                        residual_exclude_joints=["gripper"])
    keep = torch.tensor([1.0] * 6 + [0.0])
    assert torch.allclose(named.select_action(obs), absolute.select_action(obs) + obs[OBS_STATE] * keep, atol=1e-6)

def test_a_chunk_is_executed_for_n_action_steps_while_the_frame_features_follow_every_step():
    policy = make_policy(conditioning="language", chunk_size=4, n_action_steps=2, residual_action=True)
    assert policy.config.action_delta_indices == [0, 1, 2, 3]
    a, b, c = frames(3)
    with torch.no_grad():
        feature = {name: policy.model.trunk(x) for name, x in (("a", a), ("b", b), ("c", c))}
        condition, _ = policy._first_frame_condition(observation(a), 1)
        state = observation(a)[OBS_STATE]
        first = policy.model.act(feature["a"], feature["a"], condition) + state[:, None]
        second = policy.model.act(feature["b"], feature["c"], condition) + state[:, None]
    assert policy.model.out.out_features == 4 * 7
    steps = [policy.select_action(observation(x)) for x in (a, b, c)]
    assert torch.allclose(steps[0], first[:, 0], atol=1e-6) and torch.allclose(steps[1], first[:, 1], atol=1e-6)
    assert torch.allclose(steps[2], second[:, 0], atol=1e-6)  # the new chunk sees frames (b, c), not (a, c)
    policy.reset()
    assert torch.allclose(policy.select_action(observation(a)), first[:, 0], atol=1e-6)
    with pytest.raises(ValueError, match="n_action_steps"):
        make_config(chunk_size=2, n_action_steps=3)


def test_temporal_ensembling_averages_every_chunks_prediction_for_a_step():
    coeff = 0.5
    policy = make_policy(conditioning="language", chunk_size=3, residual_action=True, temporal_ensemble_coeff=coeff)
    a, b = frames(2)
    with torch.no_grad():
        feature = {name: policy.model.trunk(x) for name, x in (("a", a), ("b", b))}
        condition, _ = policy._first_frame_condition(observation(a), 1)
        state = observation(a)[OBS_STATE]
        first = policy.model.act(feature["a"], feature["a"], condition) + state[:, None]
        second = policy.model.act(feature["a"], feature["b"], condition) + state[:, None]
    assert torch.allclose(policy.select_action(observation(a)), first[:, 0], atol=1e-6)
    w_old, w_new = 1.0, torch.exp(torch.tensor(-coeff))  # exp(-coeff * i), i = 0 the oldest prediction
    blended = (w_old * first[:, 1] + w_new * second[:, 0]) / (w_old + w_new)
    assert torch.allclose(policy.select_action(observation(b)), blended, atol=1e-5)
    policy.reset()
    assert torch.allclose(policy.select_action(observation(a)), first[:, 0], atol=1e-6)
    with pytest.raises(ValueError, match="n_action_steps=1"):
        make_config(chunk_size=4, n_action_steps=2, temporal_ensemble_coeff=0.01)


def test_chunks_train_on_lerobots_action_window_without_the_padded_steps(tiny_dataset):
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies import make_pre_post_processors
    from lerobot.utils.collate import lerobot_collate_fn

    meta = dataset_meta(tiny_dataset)
    policy = make_policy(meta, conditioning="language", chunk_size=5).train()
    dataset = LeRobotDataset("local/pick", root=tiny_dataset, video_backend="pyav",
                             delta_timestamps=resolve_delta_timestamps(policy.config, meta))
    last = meta.episodes[0]["dataset_to_index"] - 2  # two steps before episode 0's end: 3 padded
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    batch = pre(lerobot_collate_fn([dataset[i] for i in (0, 20, last)]))
    assert batch[ACTION].shape == (3, 5, 7) and batch[f"{ACTION}_is_pad"][2].tolist() == [False] * 2 + [True] * 3
    with torch.no_grad():
        features = policy.model.trunk(batch[CAMERA].flatten(0, 1)).view(3, 2, -1)
        condition, _ = policy.model.condition(batch["task"], None, None)
        output = policy.model.act(features[:, 0], features[:, 1], condition)
        per_step = ((output - batch[ACTION]) ** 2).mean(-1)
        loss, _ = policy.forward(batch, reduction="none")
    assert loss[:2] == pytest.approx(per_step[:2].mean(-1).tolist(), rel=1e-5)
    assert loss[2].item() == pytest.approx(per_step[2, :2].mean().item(), rel=1e-5)  # padded steps left out
    losses, _ = fit(policy, batch, 10)
    assert losses[-1] < 0.7 * losses[0], losses


@pytest.mark.parametrize("conditioning", ["language", "attention"])
def test_only_the_sentence_changes_the_action(conditioning):
    policy = make_policy(conditioning=conditioning)
    image, = frames(1)
    red = policy.select_action(observation(image, "pick the red cup", batch=2))
    policy.reset()
    again = policy.select_action(observation(image, "pick the red cup", batch=2))
    policy.reset()
    blue = policy.select_action(observation(image, "pick the blue cup", batch=2))
    assert red.shape == (2, 7) and torch.equal(red, again) and not torch.allclose(red, blue)


def test_attention_is_computed_once_per_episode():
    policy = make_policy(conditioning="attention")
    image, = frames(1)
    policy.select_action(observation(image, "pick the red cup"))
    first = policy.last_attention.clone()
    moved = observation(image, "pick the blue cup")
    moved[OBS_OBJECTS] = SCENE[[1, 0, 2, 3, 4, 5]].reshape(1, -1)
    policy.select_action(moved)  # later sentences and detections do not re-run the attention (§3.4)
    assert torch.equal(policy.last_attention, first)
    assert first.shape == (1, 6) and torch.allclose(first.sum(), torch.tensor(1.0))


@pytest.mark.parametrize("conditioning", ["language", "attention"])
def test_save_pretrained_round_trip(conditioning, tmp_path):
    policy = make_policy(conditioning=conditioning)
    policy.save_pretrained(tmp_path)
    loaded = FCVNPolicy.from_pretrained(tmp_path)
    assert loaded.config.conditioning == conditioning
    for image in frames(3):
        assert torch.equal(policy.select_action(observation(image)), loaded.select_action(observation(image)))


def test_attention_loaded_from_a_languagepolicies_checkpoint(tmp_path):
    torch.manual_seed(3)
    lp_features = {k: FEATURES[k] for k in (OBS_STATE, OBS_OBJECTS)}
    lp = LanguagePoliciesPolicy(LanguagePoliciesConfig(input_features=lp_features, output_features=dict(ACTIONS),
                                                       device="cpu"))
    lp.save_pretrained(tmp_path / "lp")
    policy = make_policy(attention_checkpoint=str(tmp_path / "lp"))
    for name, value in lp.model.state_dict().items():
        assert torch.equal(policy.model.lp.state_dict()[name], value), name
    assert not any(p.requires_grad for p in policy.model.lp.parameters())
    assert all(p.requires_grad for p in policy.get_optim_params())
    assert policy._attention_weight() == 0.0
    trainable = make_policy(attention_checkpoint=str(tmp_path / "lp"), freeze_attention=False)
    assert all(p.requires_grad for p in trainable.model.lp.parameters()) and trainable._attention_weight() == 1.0


def test_backbone_weights_come_only_from_a_given_torchvision_file(tmp_path):
    from torchvision.models import resnet18

    torch.manual_seed(7)
    net = resnet18(weights=None)
    torch.save(net.state_dict(), tmp_path / "resnet18.pth")
    trunk = make_policy(backbone_weights_path=str(tmp_path / "resnet18.pth")).model.trunk
    assert torch.equal(trunk.body[0].weight, net.conv1.weight)
    assert torch.equal(trunk.body[7][1].bn2.running_var, net.layer4[1].bn2.running_var)
    assert not torch.equal(make_policy().model.trunk.body[0].weight, net.conv1.weight)  # default: random init


@pytest.mark.parametrize(("pooling", "width"), [("mean", 128), ("spatial_softmax", 128), ("flatten", 128 * 2 * 2)])
def test_the_small_trunks_pooling_sets_its_feature_width_and_keypoints_follow_the_image(pooling, width):
    policy = make_policy(conditioning="language", backbone="small", small_pooling=pooling)
    trunk = policy.model.trunk
    assert trunk.features == width and policy.model.image_mlp[0].in_features == 2 * width
    a, = frames(1)
    assert trunk(a).shape == (1, width)
    action = policy.select_action(observation(a))
    assert action.shape == (1, 7) and torch.isfinite(action).all()
    if pooling == "spatial_softmax":  # (x, y) expected positions in [-1, 1]
        assert trunk(a).abs().max() <= 1.0
    with pytest.raises(ValueError, match="small_pooling"):
        make_config(backbone="small", small_pooling="max")


def test_state_input_feeds_the_joints_to_the_head():
    policy = make_policy(conditioning="language", state_input=True)
    a, = frames(1)
    obs = observation(a)
    moved = {**obs, OBS_STATE: obs[OBS_STATE] + 0.3}
    first = policy.select_action(obs)
    policy.reset()
    assert not torch.allclose(first, policy.select_action(moved))  # absolute output: only the joints changed
    assert policy.model.head[0].in_features == 16 + 64 + 7
    blind = dict(FEATURES)
    del blind[OBS_STATE]
    with pytest.raises(ValueError, match="state_input=true"):
        FCVNPolicy(FCVNConfig(input_features=blind, output_features=dict(ACTIONS), device="cpu", conditioning="language",
                              state_input=True, **TINY))


# ---------------------------------------------------------------------------------------- training


def test_training_on_lerobot_frame_pairs(tiny_dataset):
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies import make_pre_post_processors
    from lerobot.utils.collate import lerobot_collate_fn

    meta = dataset_meta(tiny_dataset)
    policy = make_policy(meta, conditioning="attention").train()
    assert policy.config.observation_delta_indices == [-1, 0]
    dataset = LeRobotDataset("local/pick", root=tiny_dataset, video_backend="pyav",
                             delta_timestamps=resolve_delta_timestamps(policy.config, meta))
    first = dataset[0]
    assert first[CAMERA].shape == (2, 3, 32, 32) and first[f"{CAMERA}_is_pad"].tolist() == [True, False]
    assert torch.equal(first[CAMERA][0], first[CAMERA][1])  # lerobot repeats frame 0 as t-1, as select_action does
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    batch = pre(lerobot_collate_fn([dataset[i] for i in (0, 5, 30, 50)]))
    losses, info = fit(policy, batch, 12)
    assert set(info) == {"mse_loss", "attention_loss"} and info["attention_loss"] > 0
    assert policy.model.lp.attention.w1.weight.grad.abs().sum() > 0  # trained jointly
    assert losses[-1] < 0.7 * losses[0], losses
    assert policy.forward(batch, reduction="none")[0].shape == (4,)

    # residual_action: the training target is the same command, reached as q_t (the pair's second state) + output
    residual = make_policy(meta, conditioning="attention", residual_action=True).train()
    with torch.no_grad():
        features = residual.model.trunk(batch[CAMERA].flatten(0, 1)).view(4, 2, -1)
        condition, _ = residual._episode_attention(batch["episode_index"], batch["task"])
        output = residual.model.act(features[:, 0], features[:, 1], condition)
        expected = (((output[:, 0] + batch[OBS_STATE][:, 1]) - batch[ACTION]) ** 2).mean(-1)
        _, info = residual.forward(batch)
    assert info["mse_loss"] == pytest.approx(expected.mean().item(), rel=1e-5)


# ---------------------------------------------------------------------------------------- lerobot scripts


def run(argv: list) -> None:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=600, cwd=REPO, env=env, check=False)
    assert result.returncode == 0, result.stderr[-4000:]


def test_lerobot_train_and_eval_scripts(tiny_dataset, tmp_path):
    run([BIN / "lerobot-train", "--config_path", "configs/train/fcvn_tabletop_pick.yaml", f"--dataset.root={tiny_dataset}",
         "--policy.image_size=32", "--steps=2", "--save_freq=2", "--log_freq=1", "--batch_size=2",
         f"--output_dir={tmp_path / 'train'}"])
    checkpoint = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    assert json.loads((checkpoint / "config.json").read_text())["type"] == "fcvn"
    run([BIN / "lerobot-eval", f"--policy.path={checkpoint}", "--env.type=lang_tabletop", "--env.task=pick",
         "--env.observation_height=32", "--env.observation_width=32", "--env.episode_length=5",
         "--eval.n_episodes=1", "--eval.batch_size=1", f"--output_dir={tmp_path / 'eval'}"])
    overall = json.loads((tmp_path / "eval" / "eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 1 and 0.0 <= overall["pc_success"] <= 100.0
