"""LanguagePolicies (``--policy.type=languagepolicies``): LP's numerics, inference state, whole-episode
training, and the loop through unmodified lerobot-train / lerobot-eval."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.configs import FeatureType, PolicyFeature
from lerobot.utils.constants import ACTION, OBS_STATE

from dataset_builders.sim import build_sim
from lerobot_lang.policies.common.constants import OBS_OBJECTS
from lerobot_lang.policies.common.lp_network import gaussian_basis, hard_sigmoid
from lerobot_lang.policies.common.processor_minmax import lp_minmax_stats
from lerobot_lang.policies.languagepolicies import (
    LanguagePoliciesConfig,
    LanguagePoliciesPolicy,
)
from lerobot_lang.policies.languagepolicies.modeling_languagepolicies import (
    mc_step_loop,
)
from lerobot_lang.tasks import Protocol

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
FEATURES = {
    OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(7,)),
    OBS_OBJECTS: PolicyFeature(type=FeatureType.STATE, shape=(30,)),  # 6 detection rows of 5, flat
}
ACTIONS = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
# A red cup (21) on the left, a blue cup (23) on the right, a small red round bowl (2), three empty rows.
SCENE = torch.tensor([[21, 0.4, 0.1, 0.5, 0.2], [23, 0.4, 0.7, 0.5, 0.8], [2, 0.7, 0.4, 0.9, 0.6]] + [[0] * 5] * 3,
                     dtype=torch.float32)


def make_policy(dataset_meta=None, **overrides) -> LanguagePoliciesPolicy:
    torch.manual_seed(0)
    settings = {"device": "cpu", "mc_samples": 4, "max_length": 32, **overrides}
    config = LanguagePoliciesConfig(input_features=dict(FEATURES), output_features=dict(ACTIONS), **settings)
    return LanguagePoliciesPolicy(config, dataset_meta=dataset_meta)


def observation(task="pick the red cup", state=None, objects=SCENE, batch=1) -> dict:
    state = torch.linspace(-0.5, 0.5, 7) if state is None else state
    return {OBS_STATE: state.expand(batch, 7).clone(), OBS_OBJECTS: objects.reshape(-1).expand(batch, 30).clone(),
            "task": [task] * batch}


def act(policy, obs, seed=0) -> torch.Tensor:
    torch.manual_seed(seed)
    return policy.select_action(obs)


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("lp") / "pick"
    build_sim("pick", 3, 0, out, camera_size=(32, 32))
    return out


def dataset_meta(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    return LeRobotDatasetMetadata(f"local/{root.name}", root=root)


def sidecar(root: Path) -> list[dict]:
    return [json.loads(line) for line in (root / "meta/lerobot_lang/episodes.jsonl").read_text().splitlines()]


# ---------------------------------------------------------------------------------------- contract


def test_policy_type_is_registered_and_processors_keep_lerobot_steps(tiny_dataset):
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.factory import get_policy_class
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    assert "languagepolicies" in PreTrainedConfig.get_known_choices()
    assert get_policy_class("languagepolicies") is LanguagePoliciesPolicy
    meta = dataset_meta(tiny_dataset)
    config = make_policy().config
    pre, post = make_pre_post_processors(config, dataset_stats=meta.stats)
    names = {step._registry_name for step in [*pre.steps, *post.steps]}
    assert {"device_processor", "rename_observations_processor", "normalizer_processor",
            "unnormalizer_processor"} <= names
    # LP min-max on the state only (one range shared with the action); detections stay raw.
    state = torch.as_tensor(meta.stats[OBS_STATE]["max"], dtype=torch.float32)
    out = pre({OBS_STATE: state, OBS_OBJECTS: SCENE.reshape(-1), "task": "pick the red cup"})
    shared = lp_minmax_stats(meta.stats, config.min_norm_range)
    assert torch.equal(out[OBS_OBJECTS], SCENE.reshape(-1)) and out["task"] == ["pick the red cup"]
    assert torch.allclose(out[OBS_STATE][0], 2 * (state - torch.as_tensor(shared[OBS_STATE]["min"]))
                          / torch.as_tensor(shared[OBS_STATE]["max"] - shared[OBS_STATE]["min"]) - 1)
    assert np.array_equal(shared[OBS_STATE]["min"], shared[ACTION]["min"])
    assert (shared[OBS_STATE]["max"] - shared[OBS_STATE]["min"] >= config.min_norm_range - 1e-6).all()


# ---------------------------------------------------------------------------------------- LP numerics


def test_hard_sigmoid_is_keras2_not_torch():
    x = torch.tensor([-3.0, 0.0, 1.0, 2.5, 3.0])
    assert torch.allclose(hard_sigmoid(x), torch.tensor([0.0, 0.5, 0.7, 1.0, 1.0]))
    assert not torch.allclose(hard_sigmoid(x), torch.nn.Hardsigmoid()(x))


def test_gaussian_basis_is_unnormalised_lp_basis():
    policy = make_policy()
    centres = policy.model.motor.centres
    assert torch.allclose(centres, torch.linspace(0, 1.01, 11)) and abs(centres[1].item() - 0.101) < 1e-6
    psi = gaussian_basis(torch.zeros(1, 1), centres, 0.012)[0]
    assert psi[0].item() == 1.0
    assert psi[1].item() == pytest.approx(np.exp(-(0.101**2) / 0.024), rel=1e-5)
    assert psi.sum().item() > 1.0  # not divided by sum(psi)


def write_fake_glove(path: Path) -> Path:
    rng = np.random.default_rng(0)
    words = ["pick", "the", "red", "blue", "cup", "up", "bowl"]
    path.write_text("".join(f"{w} {' '.join(f'{v:.4f}' for v in rng.standard_normal(50))}\n" for w in words))
    return path


@pytest.mark.parametrize("encoder", ["learned", "glove", "minilm"])
def test_language_masks_padding_and_unknown_words(encoder, tmp_path):
    glove = str(write_fake_glove(tmp_path / "glove.txt")) if encoder == "glove" else None
    language = make_policy(text_encoder=encoder, glove_path=glove).model
    with torch.no_grad():
        alone, = language.encode(["pick the red cup"])
        padded, longer = language.encode(["pick the red cup", "pick the blue cup up and the red bowl"])
        assert torch.allclose(alone, padded, atol=1e-6)
        assert not torch.allclose(alone, longer)
        if encoder != "minilm":  # WordPiece knows every [a-z] word
            unknown, nothing = language.encode(["pick the qwzx red zzyzx cup", "qwzx"])
            assert torch.allclose(alone, unknown, atol=1e-6) and torch.equal(nothing, torch.zeros(32))


# ---------------------------------------------------------------------------------------- inference


def test_only_the_sentence_changes_the_action_and_shapes_follow_lerobot():
    policy = make_policy()
    red = act(policy, observation("pick the red cup", batch=2))
    policy.reset()
    blue = act(policy, observation("pick the blue cup", batch=2))
    assert red.shape == (2, 7) and not torch.allclose(red, blue)
    policy.reset()
    assert policy.predict_action_chunk(observation()).shape == (1, 1, 7)


def test_save_pretrained_round_trip_is_identical_and_small(tmp_path):
    policy = make_policy()
    policy.save_pretrained(tmp_path)
    loaded = LanguagePoliciesPolicy.from_pretrained(tmp_path)
    for step in range(3):
        obs = observation(state=torch.full((7,), 0.1 * step))
        assert torch.equal(act(policy, obs, seed=step), act(loaded, obs, seed=step))
    size = (tmp_path / "model.safetensors").stat().st_size
    assert size < 1_000_000, f"checkpoint is {size} bytes: the frozen token table leaked into it"



def test_mc_dropout_batch_equals_loop_with_the_same_seed():
    policy = make_policy(mc_samples=16).eval()
    with torch.no_grad():
        torch.manual_seed(1)
        context = torch.randn(3, policy.config.context_dim)
        h = torch.randn(3, policy.config.controller_units)
        torch.manual_seed(7)
        batched = policy._mc_step(context, h)
        torch.manual_seed(7)
        looped = mc_step_loop(policy, context, h)
    for a, b in zip(batched, looped, strict=True):
        assert torch.allclose(a, b, atol=1e-6)
    assert (batched[2] > 0).any(), "MC dropout must spread the samples"


def test_phase_stop_rule_holds_the_pose():
    policy = make_policy()
    with torch.no_grad():
        policy.model.motor.phase[-1].bias.fill_(10.0)  # hard_sigmoid -> 1: phase >= 1 at once
    first = act(policy, observation(state=torch.zeros(7)))
    assert policy.last_phase.item() >= 1.0
    for step in range(1, 4):
        assert torch.equal(act(policy, observation(state=torch.full((7,), 0.3 * step)), seed=step), first)
    with torch.no_grad():
        policy.model.motor.phase[-1].bias.fill_(-10.0)  # phase = 1 / (500 dt) < 1: keeps moving
    policy.reset()
    moving = [act(policy, observation(state=torch.full((7,), 0.3 * step))) for step in range(3)]
    assert policy.last_phase.item() < 1.0 and not torch.allclose(moving[1], moving[2])


def test_reset_clears_the_episode():
    policy, fresh = make_policy(), make_policy()
    for step in range(3):
        act(policy, observation("pick the red cup", state=torch.full((7,), 0.2 * step), objects=SCENE.flip(0)))
    policy.reset()
    assert policy.last_confidence is None and policy.last_phase is None
    obs = observation("pick the blue cup")
    assert torch.equal(act(policy, obs), act(fresh, obs))


@pytest.mark.parametrize("adaptive", [False, True])
def test_adaptive_model_re_perceives_one_shot_keeps_its_first_context(adaptive, monkeypatch):
    # (the one-shot default: restart_on_new_command=False, one command per episode)
    policy, reference = make_policy(adaptive=adaptive), make_policy(adaptive=adaptive)
    encoded = []
    encode = policy.model.encode
    monkeypatch.setattr(policy.model, "encode", lambda sentences: encoded.append(list(sentences)) or encode(sentences))
    moved = SCENE[[1, 0, 2, 3, 4, 5]]  # the two cups swap places
    for p in (policy, reference):
        act(p, observation("pick the red cup"))
    changed_task = act(policy, observation("pick the blue cup"), seed=1)
    changed_scene = act(policy, observation("pick the blue cup", objects=moved), seed=2)
    unchanged_task = act(reference, observation("pick the red cup"), seed=1)
    unchanged_scene = act(reference, observation("pick the red cup"), seed=2)
    if adaptive:
        assert encoded == [["pick the red cup"], ["pick the blue cup"]]
        assert not torch.allclose(changed_task, unchanged_task) and not torch.allclose(changed_scene, unchanged_scene)
    else:
        assert encoded == [["pick the red cup"]]
        assert torch.equal(changed_task, unchanged_task) and torch.equal(changed_scene, unchanged_scene)


@pytest.mark.parametrize("adaptive", [False, True])
def test_a_new_command_restarts_that_element_only(adaptive):
    policy, fresh = make_policy(restart_on_new_command=True, adaptive=adaptive), make_policy(adaptive=adaptive)
    two = lambda first, second, state: {**observation(first, state=state, batch=2), "task": [first, second]}
    for step in range(5):
        act(policy, two("pick the red cup", "pick the red cup", torch.full((7,), 0.1 * step)))
    now = torch.full((7,), 0.3)
    restarted = act(policy, two("pick the red cup", "pour all of it into the yellow bowl", now), seed=7)
    reference = act(fresh, two("pick the red cup", "pour all of it into the yellow bowl", now), seed=7)
    torch.testing.assert_close(restarted[1], reference[1])  # a new LP run from the current state
    assert not torch.allclose(restarted[0], reference[0])  # element 0 carries on with its first run
    torch.testing.assert_close(policy.last_phase[1], fresh.last_phase[1])  # its phase starts over
    assert policy._tasks == ["pick the red cup", "pour all of it into the yellow bowl"]


# ---------------------------------------------------------------------------------------- training


def test_episode_cache_gives_whole_episodes_from_their_start(tiny_dataset):
    policy = make_policy(dataset_meta(tiny_dataset), max_length=64)
    entries = sidecar(tiny_dataset)
    draw = policy.episodes.draw(torch.tensor([1, 1, 0]), paraphrase_prob=0.0)
    lengths = [entries[i]["length"] for i in (1, 1, 0)]
    assert draw.length.tolist() == lengths and draw.mask.sum(1).tolist() == lengths
    assert torch.equal(draw.targets[0], draw.targets[1]) and draw.sentences[draw.sentence_ids[2, 0]] == entries[0]["task"]
    assert draw.phase[0, 0] == 0 and draw.phase[0, lengths[0] - 1] == 1 and draw.phase[0, -1] == 1
    assert (draw.target_slots[:, 0].sum(1) == 1).all()  # exactly one detection row is the target cup
    assert draw.targets.abs().max() <= 1 + 1e-5 and draw.start.abs().max() <= 1 + 1e-5
    short = make_policy(dataset_meta(tiny_dataset), max_length=20).episodes.draw(torch.tensor([0]), 0.0)
    assert short.length.item() == 20 and short.mask.all()  # longer episodes are resampled to T (LP)


def test_subtask_training_draws_each_subtask_from_its_own_start(tmp_path):
    from lerobot.policies.factory import make_pre_post_processors

    root = tmp_path / "pick_pour"
    build_sim("pick_pour", 2, 0, root, camera_size=(32, 32))
    first, entry = sidecar(root)  # draw from episode 1: its global index starts at episode 0's length
    pick, pour = entry["subtasks"]
    policy = make_policy(dataset_meta(root), max_length=256, train_on_subtasks=True)
    # through lerobot's preprocessor, as lerobot-train hands it over (it drops frame_index, keeps index)
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=dataset_meta(root).stats)
    index = torch.tensor([pick["start"], pour["start"] + 3]) + first["length"]
    batch = pre({OBS_STATE: torch.zeros(2, 7), OBS_OBJECTS: torch.zeros(2, 30), ACTION: torch.zeros(2, 7),
                 "task": ["x", "x"], "episode_index": torch.tensor([1, 1]), "index": index,
                 "frame_index": torch.tensor([0, 0])})
    draw = policy.episodes.draw(batch["episode_index"], 0.0, index=batch["index"])
    assert draw.sentences == [pick["text"], pour["text"]]
    assert draw.length.tolist() == [pick["end"] - pick["start"], pour["end"] - pour["start"]]
    whole = make_policy(dataset_meta(root), max_length=256).episodes.draw(torch.tensor([1]), 0.0)
    torch.testing.assert_close(draw.targets[1, 0], whole.targets[0, pour["start"]])  # the pour starts mid-episode
    cup, bowl = (draw.target_slots[i, 0].argmax().item() for i in (0, 1))
    assert cup != bowl and draw.objects[0, 0, cup, 0] >= 21 and draw.objects[1, 0, bowl, 0] <= 20  # cup ids 21-23
    torch.manual_seed(0)
    augmented = policy.episodes.draw(torch.tensor([1] * 8), 1.0, index=index[1:].repeat(8))
    assert pour["text"] not in augmented.sentences and all(s.split()[0] != "grab" for s in augmented.sentences)


def test_interjections_switch_the_training_sentence_and_target(tmp_path):
    root = tmp_path / "interjection"
    build_sim("pick", 1, 3, root, camera_size=(32, 32), protocol=Protocol(interjection=True))
    entry = sidecar(root)[0]
    assert entry["interjections"], "the interjection protocol should change the command"
    frame = entry["interjections"][0]["frame"]
    draw = make_policy(dataset_meta(root), max_length=256, adaptive=True).episodes.draw(torch.tensor([0]), 0.0)
    assert draw.sentences == [entry["task"], entry["interjections"][0]["text"]]
    assert draw.sentence_ids[0, frame - 1] == 0 and draw.sentence_ids[0, frame] == 1
    target_rows = draw.target_slots[0, 0].argmax(), draw.target_slots[0, frame:].amax(0).argmax()
    assert target_rows[0] != target_rows[1]


@pytest.mark.parametrize("adaptive", [False, True])
def test_training_loss_decreases(tiny_dataset, adaptive):
    policy = make_policy(dataset_meta(tiny_dataset), max_length=64, adaptive=adaptive).train()
    optimizer = torch.optim.Adam(policy.parameters(), lr=1e-3)
    batch = {"episode_index": torch.tensor([0, 1, 2, 1])}
    losses = []
    for _ in range(30):
        loss, info = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert set(info) == {"attention_loss", "trajectory_loss", "phase_loss", "weight_loss", "dt_loss"}
    assert np.mean(losses[-5:]) < 0.7 * np.mean(losses[:3]), losses
    per_sample, _ = policy.forward(batch, reduction="none")
    assert per_sample.shape == (4,)


@pytest.mark.parametrize("adaptive", [False, True])
def test_the_fast_rollout_gives_todays_losses_and_gradients_on_the_same_batch(tiny_dataset, adaptive):
    """rollout_active (each trajectory's own steps, context terms once) against the plain rollout."""
    policy = make_policy(dataset_meta(tiny_dataset), max_length=64, adaptive=adaptive).train()
    draw = policy.episodes.draw(torch.tensor([0, 1, 2, 1, 0]), paraphrase_prob=0.0)
    assert len(set(draw.length.tolist())) > 1  # trajectories of different lengths: the active set shrinks
    results = []
    for reference in (True, False):
        policy.zero_grad()
        torch.manual_seed(3)  # the same dropout mask in the duration head
        losses = policy._losses(draw, reference=reference)
        sum(loss.sum() for loss in losses.values()).backward()
        results.append((losses, [p.grad.clone() for p in policy.parameters() if p.grad is not None]))
    (today, today_grads), (fast, fast_grads) = results
    for name in today:
        torch.testing.assert_close(fast[name], today[name], atol=1e-6, rtol=0)
    assert len(today_grads) == len(fast_grads)
    for a, b in zip(today_grads, fast_grads, strict=True):
        torch.testing.assert_close(b, a, atol=1e-5, rtol=1e-5)


def test_onehot_object_encoding_feeds_the_attention_one_hot_ids(tiny_dataset):
    from lerobot_lang.policies.common.lp_network import attention_rows

    rows = attention_rows(SCENE, "onehot")
    assert rows.shape == (6, 28) and rows[0, 21] == 1 and rows[2, 2] == 1 and rows[3, 0] == 1  # empty row: id 0
    assert torch.equal(rows[:, 24:], SCENE[:, 1:]) and torch.equal(attention_rows(SCENE, "scalar"), SCENE)
    policy = make_policy(dataset_meta(tiny_dataset), max_length=64, object_encoding="onehot").train()
    assert policy.model.attention.w1.in_features == 32 + 28
    loss, _ = policy.forward({"episode_index": torch.tensor([0, 1])})
    loss.backward()
    assert torch.isfinite(loss) and act(policy, observation()).shape == (1, 7)
    with pytest.raises(ValueError, match="object_encoding"):
        make_policy(object_encoding="embedding")


def test_uniform_sampling_draws_every_trajectory_alike(tiny_dataset):
    """LP's own sampling: trajectory_batch_size draws from the whole cache, whatever the frame batch."""
    policy = make_policy(dataset_meta(tiny_dataset), max_length=64, trajectory_sampling="uniform",
                         trajectory_batch_size=300)
    torch.manual_seed(0)
    draw = policy._draw({"episode_index": torch.tensor([0, 0])})
    assert len(draw.length) == 300
    _, counts = torch.unique(draw.targets[:, -1], dim=0, return_counts=True)  # each episode's final pose
    assert len(counts) == 3 and counts.min() > 70  # ~100 draws each (frames sampling favours the longest)
    with pytest.raises(ValueError, match="trajectory_sampling"):
        make_policy(trajectory_sampling="lengths")


def test_task_aug_paraphrases_reach_forward(tiny_dataset, monkeypatch):
    policy = make_policy(dataset_meta(tiny_dataset), max_length=64, task_aug_prob=0.5).train()
    entries = sidecar(tiny_dataset)
    encoded = []
    encode = policy.model.encode
    monkeypatch.setattr(policy.model, "encode", lambda sentences: encoded.extend(sentences) or encode(sentences))
    torch.manual_seed(0)
    for _ in range(10):
        policy.forward({"episode_index": torch.tensor([0, 1, 2])})
    tasks = {e["task"] for e in entries}
    paraphrases = {p for e in entries for p in e["task_aug"]}
    assert set(encoded) <= tasks | paraphrases
    assert set(encoded) & tasks and len(set(encoded) & paraphrases) >= 3
    encoded.clear()
    policy.eval().forward({"episode_index": torch.tensor([0, 1, 2])})  # no augmentation in eval mode
    assert encoded == [e["task"] for e in entries]


# ---------------------------------------------------------------------------------------- lerobot scripts


def run(argv: list) -> None:
    result = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=600, cwd=REPO, check=False)
    assert result.returncode == 0, result.stderr[-4000:]


def test_lerobot_train_and_eval_scripts(tiny_dataset, tmp_path):
    run([BIN / "lerobot-train", "--config_path", "configs/train/lp_tabletop_pick.yaml",
         f"--dataset.root={tiny_dataset}", "--steps=2", "--save_freq=2", "--log_freq=1", "--batch_size=4", "--policy.max_length=64",
         f"--output_dir={tmp_path / 'train'}"])
    checkpoint = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    assert json.loads((checkpoint / "config.json").read_text())["type"] == "languagepolicies"
    eval_flags = ["--env.episode_length=10", "--eval.n_episodes=1", "--eval.batch_size=1", "--policy.mc_samples=4"]
    run([BIN / "lerobot-eval", f"--policy.path={checkpoint}", "--env.type=lang_tabletop", "--env.task=pick",
         *eval_flags, f"--output_dir={tmp_path / 'eval'}"])
    run([BIN / "lerobot-eval", "--config_path", "configs/eval/lp_tabletop_pick.yaml", f"--policy.path={checkpoint}",
         *eval_flags, f"--output_dir={tmp_path / 'eval_yaml'}"])
    for out in ("eval", "eval_yaml"):
        overall = json.loads((tmp_path / out / "eval_info.json").read_text())["overall"]
        assert overall["n_episodes"] == 1 and 0.0 <= overall["pc_success"] <= 100.0
