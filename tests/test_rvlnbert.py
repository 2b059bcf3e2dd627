"""rvlnbert (``--policy.type=rvlnbert``): the recurrent state token, B.1 box encoding, decision by
attention scores, window training, save/load, the lerobot-train / lerobot-eval loop and the A2C CLI."""

import itertools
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
from lerobot_lang.cli import main
from lerobot_lang.policies.common.constants import OBS_OBJECTS
from lerobot_lang.policies.rvlnbert import RVLNBertConfig, RVLNBertPolicy
from lerobot_lang.policies.rvlnbert.modeling_rvlnbert import MASKED, box_encoding
from lerobot_lang.sidecar import read_episode_entries
from lerobot_lang.tasks import Protocol

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
CAMERA = "observation.images.top"
FEATURES = {
    OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(7,)),
    OBS_OBJECTS: PolicyFeature(type=FeatureType.STATE, shape=(30,)),  # 6 detection rows of 5, flat
    CAMERA: PolicyFeature(type=FeatureType.VISUAL, shape=(3, 32, 32)),
}
ACTIONS = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(7,))}
# A red cup (21) on the left, a blue cup (23) on the right, a yellow bowl (2), three empty rows.
SCENE = torch.tensor([[21, 0.4, 0.1, 0.5, 0.2], [23, 0.4, 0.7, 0.5, 0.8], [2, 0.7, 0.4, 0.9, 0.6]] + [[0] * 5] * 3,
                     dtype=torch.float32)
TINY = {"d_model": 32, "n_heads": 2, "ffn_dim": 64, "n_language_layers": 1, "n_layers": 2, "image_size": 32,
        "n_steps": 4}


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One intra-op thread: on a shared 2-core machine torch's thread pool mostly spins."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def make_policy(dataset_meta=None, **overrides) -> RVLNBertPolicy:
    torch.manual_seed(0)
    config = RVLNBertConfig(input_features=dict(FEATURES), output_features=dict(ACTIONS), device="cpu",
                            **{**TINY, **overrides})
    return RVLNBertPolicy(config, dataset_meta=dataset_meta).eval()


def observation(task="pick the red cup", state=None, batch=1, image_seed=0) -> dict:
    state = torch.linspace(-0.5, 0.5, 7) if state is None else state
    image = torch.rand(1, 3, 32, 32, generator=torch.Generator().manual_seed(image_seed))
    return {CAMERA: image.expand(batch, -1, -1, -1).clone(), OBS_STATE: state.expand(batch, 7).clone(),
            OBS_OBJECTS: SCENE.reshape(-1).expand(batch, 30).clone(), "task": [task] * batch}


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rvlnbert") / "pick"
    build_sim("pick", 2, 0, out, camera_size=(32, 32))
    return out


def dataset_meta(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    return LeRobotDatasetMetadata(f"local/{root.name}", root=root)


# ---------------------------------------------------------------------------------------- tokens


def test_box_encoding_is_b1_position_feature():
    row = torch.tensor([21.0, 0.2, 0.1, 0.6, 0.5])  # [class, ymin, xmin, ymax, xmax]
    # p = [x_tl / W, y_tl / H, x_br / W, y_br / H, w h / (W H)] with boxes already in [0, 1]
    assert torch.allclose(box_encoding(row), torch.tensor([0.1, 0.2, 0.5, 0.6, 0.4 * 0.4]))


def test_empty_detection_rows_get_no_target_probability():
    policy = make_policy()
    policy.select_action(observation())
    probs = policy.last_target_probs[0]
    assert probs.shape == (6,) and torch.allclose(probs.sum(), torch.tensor(1.0))
    assert (probs[3:] < 1e-6).all() and (probs[:3] > 0).all()
    out = policy.model.step(policy._state, policy._language, observation()[OBS_STATE], SCENE[None], observation()[CAMERA])
    assert (out.target_logits[0, 3:] == MASKED).all() and out.object_valid[0].tolist() == [True] * 3 + [False] * 3


# ---------------------------------------------------------------------------------------- recurrence


def test_state_token_starts_at_cls_changes_every_step_and_reset_clears_it():
    policy, fresh = make_policy(), make_policy()
    obs = observation()
    first = policy.select_action(obs)
    with torch.no_grad():
        cls = policy.model.encode(obs["task"]).cls
        rows = obs[OBS_OBJECTS].reshape(1, -1, 5)  # the model takes (B, N, 5) rows; the feature is (B, 30)
        expected = policy.model.step(cls, policy._language, obs[OBS_STATE], rows, obs[CAMERA])
    assert torch.allclose(first, expected.action, atol=1e-6)  # s_0 is the instruction's [CLS] output
    states, actions = [policy._state.clone()], [first]
    for _ in range(3):  # the same observation: only the carried state differs
        actions.append(policy.select_action(obs))
        states.append(policy._state.clone())
    for earlier, later in itertools.pairwise(states):
        assert not torch.allclose(earlier, later)
    assert not torch.allclose(actions[0], actions[1])
    policy.reset()
    assert policy._state is None and policy.last_target_probs is None
    assert torch.equal(policy.select_action(obs), fresh.select_action(obs))


@pytest.mark.parametrize("inference_memory", ["window", "carry"])
def test_window_inference_forgets_what_came_before_the_training_window(inference_memory):
    # two episodes that differ only before their last n_steps observations: a window policy then acts
    # alike (training never shows it anything older); a carrying one still remembers the start
    policies = [make_policy(n_steps=3, inference_memory=inference_memory) for _ in range(2)]
    for policy, start in zip(policies, (-0.5, 0.5), strict=True):
        for k in range(2):
            policy.select_action(observation(state=torch.full((7,), start), image_seed=10 + k))
    tails = [[policy.select_action(observation(state=torch.full((7,), 0.1 * k), image_seed=k)) for k in range(3)]
             for policy in policies]
    assert torch.equal(tails[0][-1], tails[1][-1]) == (inference_memory == "window")
    assert not torch.equal(tails[0][0], tails[1][0])  # inside the window the start still counts


def test_a_counter_order_restarts_only_its_element_from_the_new_instructions_cls():
    policy, kept, fresh = make_policy(), make_policy(restart_on_new_command=False), make_policy()
    first = observation("pick the red cup", batch=2)
    for p in (policy, kept):
        for _ in range(3):
            p.select_action(first)
    order = {**first, "task": ["pick the red cup", "pick the blue cup"]}
    before = policy._state.clone()
    after_order = policy.select_action(order)
    start = fresh.select_action(observation("pick the blue cup", batch=2))  # a new episode under that sentence
    assert torch.allclose(after_order[1], start[1], atol=1e-6)  # element 1 starts over from the new [CLS]
    assert not torch.allclose(after_order[0], start[0])  # element 0 carries its state on
    assert policy._tasks == order["task"] and not torch.allclose(before[0], policy._state[0])
    kept.select_action(order)
    assert kept._tasks == first["task"]  # restart_on_new_command=False keeps the first instruction


def test_inference_memory_must_be_known():
    with pytest.raises(ValueError, match="inference_memory"):
        make_policy(inference_memory="forever")


def test_only_the_sentence_changes_the_action():
    policy = make_policy()
    red = policy.select_action(observation("pick the red cup", batch=2))
    policy.reset()
    blue = policy.select_action(observation("pick the blue cup", batch=2))
    assert red.shape == (2, 7) and not torch.allclose(red, blue)
    policy.reset()
    assert policy.predict_action_chunk(observation()).shape == (1, 1, 7)


def test_padded_window_frames_keep_the_state_at_cls(monkeypatch):
    """A window whose first frames precede the episode start trains exactly as the shorter window."""
    policy = make_policy(dropout=0.0).train()
    monkeypatch.setattr(policy, "_target_slots", lambda batch: torch.tensor([[1.0, 0, 0, 0, 0, 0]]))
    torch.manual_seed(5)
    window = {OBS_STATE: torch.rand(1, 4, 7), OBS_OBJECTS: SCENE.reshape(-1).expand(1, 4, 30).clone(),
              CAMERA: torch.rand(1, 4, 3, 32, 32), ACTION: torch.rand(1, 4, 7), "task": ["pick the red cup"],
              f"{OBS_STATE}_is_pad": torch.tensor([[True, True, False, False]])}
    short = {k: v[:, 2:] if isinstance(v, torch.Tensor) else v for k, v in window.items()}
    padded_loss, info = policy.forward(window)
    assert torch.allclose(padded_loss, policy.forward(short)[0], atol=1e-6)
    assert set(info) == {"mse_loss", "target_loss"}


def test_window_training_reduces_the_losses(tiny_dataset):
    from lerobot.datasets.factory import resolve_delta_timestamps
    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from lerobot.policies import make_pre_post_processors
    from lerobot.utils.collate import lerobot_collate_fn

    meta = dataset_meta(tiny_dataset)
    policy = make_policy(meta).train()
    assert policy.config.observation_delta_indices == [-3, -2, -1, 0] == policy.config.action_delta_indices
    dataset = LeRobotDataset("local/pick", root=tiny_dataset, video_backend="pyav",
                             delta_timestamps=resolve_delta_timestamps(policy.config, meta))
    pre, _ = make_pre_post_processors(policy.config, dataset_stats=meta.stats)
    batch = pre(lerobot_collate_fn([dataset[i] for i in (1, 10, 30, 60)]))
    assert batch[OBS_STATE].shape == (4, 4, 7) and batch[f"{OBS_STATE}_is_pad"][0].tolist() == [True, True, False, False]  # frame 1
    slots = policy._target_slots(batch)
    assert (slots.sum(1) == 1).all()  # exactly one detection row is the target cup
    optimizer = torch.optim.Adam(policy.parameters(), lr=3e-3)
    losses = []
    for _ in range(15):
        loss, _ = policy.forward(batch)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    assert losses[-1] < 0.7 * losses[0], losses
    assert policy.forward(batch, reduction="none")[0].shape == (4,)


def test_a_counter_order_episode_trains_on_the_command_and_target_in_force_at_each_frame(tmp_path):
    """After an interjection the window's task is the new command and the target loss its object."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path / "interjection"
    build_sim("pick", 1, 3, root, camera_size=(32, 32), protocol=Protocol(interjection=True))
    dataset = LeRobotDataset("local/interjection", root=root, video_backend="pyav")
    (entry,) = read_episode_entries(root)
    frame, text = entry["interjections"][0]["frame"], entry["interjections"][0]["text"]
    assert dataset[frame - 1]["task"] == entry["task"] and dataset[frame]["task"] == text
    policy = make_policy(dataset_meta(root))
    index = torch.tensor([frame - 1, frame, dataset.num_frames - 1])
    slots = policy._target_slots({"episode_index": torch.zeros(3, dtype=torch.long), "index": index,
                                  OBS_STATE: torch.zeros(3, 7)})
    assert (slots.sum(1) == 1).all()
    before, after, last = slots.argmax(1).tolist()
    assert before != after == last


def test_save_pretrained_round_trip(tmp_path):
    policy = make_policy()
    policy.save_pretrained(tmp_path)
    loaded = RVLNBertPolicy.from_pretrained(tmp_path)
    for step in range(3):
        obs = observation(state=torch.full((7,), 0.1 * step))
        assert torch.equal(policy.select_action(obs), loaded.select_action(obs))
    assert (tmp_path / "model.safetensors").stat().st_size < 5_000_000  # the frozen MiniLM table is not stored


# ---------------------------------------------------------------------------------------- scripts


def run(argv: list) -> None:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=600, cwd=REPO, env=env, check=False)
    assert result.returncode == 0, result.stderr[-4000:]


@pytest.fixture(scope="module")
def trained(tiny_dataset, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("rvlnbert_train") / "train"
    run([BIN / "lerobot-train", "--config_path", "configs/train/rvlnbert_tabletop_pick.yaml",
         f"--dataset.root={tiny_dataset}", "--policy.n_steps=4", "--steps=2", "--save_freq=2", "--log_freq=1",
         "--batch_size=2", f"--output_dir={out}"])
    return out / "checkpoints" / "last" / "pretrained_model"


def test_lerobot_train_and_eval_scripts(trained, tmp_path):
    assert json.loads((trained / "config.json").read_text())["type"] == "rvlnbert"
    run([BIN / "lerobot-eval", f"--policy.path={trained}", "--env.type=lang_tabletop", "--env.task=pick",
         "--env.observation_height=32", "--env.observation_width=32", "--env.episode_length=5",
         "--eval.n_episodes=1", "--eval.batch_size=1", f"--output_dir={tmp_path / 'eval'}"])
    overall = json.loads((tmp_path / "eval" / "eval_info.json").read_text())["overall"]
    assert overall["n_episodes"] == 1 and 0.0 <= overall["pc_success"] <= 100.0


def test_a2c_fine_tunes_and_writes_a_loadable_checkpoint(trained, tiny_dataset, tmp_path, capsys):
    out = tmp_path / "a2c"
    code = main(["a2c", "--policy", str(trained), "--dataset", str(tiny_dataset), "--out", str(out), "--updates", "1",
                     "--episodes-per-update", "1", "--max-steps", "3", "--eval-episodes", "0",
                     "--camera-size", "32x32", "--il-batch-size", "2"])
    assert code == 0 and not out.with_name("a2c.tmp").exists()
    row = json.loads((out / "log.jsonl").read_text().splitlines()[0])
    assert set(row) == {"update", "rl_loss", "il_loss", "return", "success", "steps"}
    before = RVLNBertPolicy.from_pretrained(trained).model.state_dict()
    after = RVLNBertPolicy.from_pretrained(out / "pretrained_model").model.state_dict()
    assert any(not torch.equal(before[k], after[k]) for k in before)  # one update moved the weights
    assert (out / "a2c_head.pt").is_file() and (out / "pretrained_model" / "policy_preprocessor.json").is_file()


def test_a2c_cli_help_and_one_line_errors(tmp_path):
    help_text = subprocess.run([str(Path(sys.executable).parent / "lerobot-lang"), "a2c", "--help"], capture_output=True,
                               text=True, cwd=REPO, check=False).stdout
    assert "examples:" in help_text and "--il-weight" in help_text
    (tmp_path / "ckpt").mkdir()
    (tmp_path / "ckpt" / "config.json").write_text(json.dumps({"type": "act"}))
    result = subprocess.run([str(Path(sys.executable).parent / "lerobot-lang"), "a2c", "--policy", str(tmp_path / "ckpt"),
                             "--dataset", str(tmp_path), "--out", str(tmp_path / "out")],
                            capture_output=True, text=True, cwd=REPO, check=False)
    assert result.returncode == 2 and "config.json: field 'type' is 'act'" in result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_residual_action_adds_the_predicted_change_to_the_current_joints():
    assert make_policy().config.residual_action is False  # the default: the command itself
    policy = make_policy(residual_action=None)
    assert policy.config.residual_action is True  # None: the same 7 joints, one shared range
    torch.nn.init.zeros_(policy.model.action_head[-1].weight)
    torch.nn.init.zeros_(policy.model.action_head[-1].bias)
    state = torch.linspace(-0.3, 0.6, 7)
    assert torch.allclose(policy.select_action(observation(state=state)), state[None])
    absolute = make_policy(residual_action=False)
    torch.nn.init.zeros_(absolute.model.action_head[-1].weight)
    torch.nn.init.zeros_(absolute.model.action_head[-1].bias)
    assert torch.equal(absolute.select_action(observation(state=state)), torch.zeros(1, 7))
    with pytest.raises(ValueError, match="residual_action=true"):
        make_policy(residual_action=True, shared_state_action_range=False)
    named = make_policy(residual_action=True, action_feature_names=["j1", "j2", "j3", "j4", "j5", "j6", "gripper"],
                        residual_exclude_joints=["gripper"])
    torch.nn.init.zeros_(named.model.action_head[-1].weight)
    torch.nn.init.zeros_(named.model.action_head[-1].bias)
    keep = torch.tensor([1.0] * 6 + [0.0])  # the gripper stays absolute (residual_exclude_joints)
    assert torch.allclose(named.select_action(observation(state=state)), (state * keep)[None])


# ---------------------------------------------------------------------------------------- action chunks


def test_chunk_training_reads_each_window_frames_chunk_and_leaves_out_steps_past_the_episode(monkeypatch):
    policy = make_policy(dropout=0.0, chunk_size=3).train()
    assert policy.config.action_delta_indices == [-3, -2, -1, 0, 1, 2]  # 4 window frames, each with 3 commands
    monkeypatch.setattr(policy, "_target_slots", lambda batch: torch.tensor([[1.0, 0, 0, 0, 0, 0]]))
    torch.manual_seed(5)
    actions = torch.rand(1, 6, 7)
    window = {OBS_STATE: torch.rand(1, 4, 7), OBS_OBJECTS: SCENE.reshape(-1).expand(1, 4, 30).clone(),
              CAMERA: torch.rand(1, 4, 3, 32, 32), ACTION: actions, "task": ["pick the red cup"],
              f"{ACTION}_is_pad": torch.tensor([[False] * 5 + [True]])}  # the episode ends after entry 4
    loss, _ = policy.forward(window)
    far = {**window, ACTION: torch.cat([actions[:, :5], torch.full((1, 1, 7), 1e3)], dim=1)}
    assert torch.allclose(loss, policy.forward(far)[0], atol=1e-6)  # a padded command is not in the loss
    near = {**window, ACTION: actions + 0.5 * (torch.arange(6) == 4)[None, :, None]}
    assert not torch.allclose(loss, policy.forward(near)[0])  # the last frame's second command is


@pytest.mark.parametrize("n_action_steps", [1, 3])
def test_select_action_runs_a_chunks_commands_in_turn_while_the_state_advances(n_action_steps):
    policy = make_policy(chunk_size=3, n_action_steps=n_action_steps)
    reference = make_policy(chunk_size=3)
    observations = [observation(state=torch.full((7,), 0.1 * k), image_seed=k) for k in range(4)]
    commands = [policy.select_action(obs) for obs in observations]
    chunks = [reference.predict_action_chunk(obs) for obs in observations]
    expected = [chunks[0][:, 0], chunks[0][:, 1], chunks[0][:, 2], chunks[3][:, 0]] if n_action_steps == 3 else \
        [chunk[:, 0] for chunk in chunks]
    for command, want in zip(commands, expected, strict=True):
        assert torch.allclose(command, want, atol=1e-6)
    assert torch.allclose(policy._state, reference._state)  # every observation advanced the state token


def test_temporal_ensembling_blends_every_chunks_prediction_for_the_step():
    policy = make_policy(chunk_size=3, temporal_ensemble_coeff=0.0)  # equal weights: the plain mean
    reference = make_policy(chunk_size=3)
    observations = [observation(state=torch.full((7,), 0.1 * k), image_seed=k) for k in range(3)]
    commands = [policy.select_action(obs) for obs in observations]
    chunks = [reference.predict_action_chunk(obs) for obs in observations]
    assert torch.allclose(commands[0], chunks[0][:, 0], atol=1e-6)
    assert torch.allclose(commands[2], (chunks[0][:, 2] + chunks[1][:, 1] + chunks[2][:, 0]) / 3, atol=1e-5)
    with pytest.raises(ValueError, match="n_action_steps=1"):
        make_policy(chunk_size=3, n_action_steps=2, temporal_ensemble_coeff=0.01)
