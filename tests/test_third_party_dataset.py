"""A LeRobot user's own dataset (issue 13): another robot, another camera name, no detections, no sidecar.

The dataset is written here with lerobot's own writer (``LeRobotDataset.create / add_frame /
save_episode``): a 14-d state, a 4-d action, one 96x96 camera ``observation.images.front``, two task
strings and an empty-table episode 0. ``lerobot-lang augment asor-clutter`` adds ASOR's streams to a
copy; unmodified ``lerobot-train`` trains every image policy 3 steps on it (the ASOR types on the
copy); each checkpoint is loaded back with ``from_pretrained`` and driven through lerobot-eval's
own ``rollout`` in a tiny gymnasium env defined here, whose observation keys are the dataset's.
The two policy types that need detections stop before training, with one line naming them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import ClassVar

import gymnasium as gym
import numpy as np
import pytest
import torch
from lerobot.utils.constants import ACTION, OBS_STATE

from lerobot_lang.cli import main as lerobot_lang
from lerobot_lang.policies.common.features import (
    missing_detections_message,
    pick_camera,
    same_joint_names,
)
from lerobot_lang.policies.common.processor_minmax import lp_minmax_stats

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
ASOR_GRID = Path("/work/shared/fixtures/asor_objects_grid")  # ASOR's cut-outs, as tests/test_augment.py
CAMERA = "observation.images.front"
SIZE = 96
STATE_NAMES = [f"arm_{i}" for i in range(7)] + [f"arm_{i}_vel" for i in range(7)]
ACTION_NAMES = ["ee_dx", "ee_dy", "ee_dz", "gripper"]
TASKS = ("pick up the cube", "push the cube to the left")
VAEGAN_TINY = ["--policy.widths=[8,8,16,16]", "--policy.latent_dim=8", "--policy.motor_hidden=16",
               "--policy.mdn_components=3", "--policy.sequence_length=2"]
TINY = {  # policy type -> (trains on the ASOR copy, --policy.* flags)
    "fcvn": (False, ["--policy.conditioning=language", "--policy.image_size=32", "--policy.image_dims=[16]",
                     "--policy.head_dims=[8]"]),
    "vaegan_mdn": (False, VAEGAN_TINY),
    "tfa": (False, [*VAEGAN_TINY, "--policy.attention_grid=8"]),
    "asor_ia": (True, VAEGAN_TINY),
    "asor_ea": (True, [*VAEGAN_TINY, "--policy.attention_grid=8"]),
    "rvlnbert": (False, ["--policy.d_model=32", "--policy.n_heads=2", "--policy.ffn_dim=64",
                         "--policy.n_language_layers=1", "--policy.n_layers=1", "--policy.image_size=32",
                         "--policy.n_steps=2"]),
}
pytestmark = pytest.mark.skipif(not ASOR_GRID.is_dir(), reason="the ASOR cut-out fixture is not available")


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """Tiny nets on a shared 2-core machine: torch's thread pool only spins."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def cube_frame(t: int, cube: bool) -> np.ndarray:
    frame = np.full((SIZE, SIZE, 3), 70, np.uint8)
    frame[:, : 10 * t + 10] = 170  # an "arm" sweeping across
    if cube:
        frame[44:60, 40:56] = (200, 40, 40)
    return frame


@pytest.fixture(scope="module")
def user_dataset(tmp_path_factory) -> Path:
    """4 episodes x 6 frames; episode 0 shows the empty table (ASOR's O_E source)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path_factory.mktemp("user") / "cube"
    features = {
        OBS_STATE: {"dtype": "float32", "shape": (14,), "names": STATE_NAMES},
        ACTION: {"dtype": "float32", "shape": (4,), "names": ACTION_NAMES},
        CAMERA: {"dtype": "video", "shape": (SIZE, SIZE, 3), "names": ["height", "width", "channels"]},
    }
    dataset = LeRobotDataset.create(repo_id="local/cube", fps=10, features=features, root=root, use_videos=True,
                                    robot_type="other_arm")
    rng = np.random.default_rng(0)
    for episode in range(4):
        for t in range(6):
            state = np.concatenate([np.full(7, 0.1 * t), rng.normal(0, 0.05, 7)]).astype(np.float32)
            dataset.add_frame({OBS_STATE: state, ACTION: rng.normal(0, 1, 4).astype(np.float32),
                               CAMERA: cube_frame(t, cube=episode > 0), "task": TASKS[episode % 2]})
        dataset.save_episode()
    dataset.finalize()
    return root


@pytest.fixture(scope="module")
def augmented(user_dataset) -> Path:
    out = user_dataset.parent / "cube_asor"
    code = lerobot_lang(["augment", "asor-clutter", "--root", str(user_dataset), "--out", str(out),
                         "--sprites", str(ASOR_GRID), "--empty-episode", "0"])
    assert code == 0
    return out


# lerobot's console script is ``lerobot-train = lerobot.scripts.lerobot_train:main``: the trainings run
# that entry point, one command line after the other in ONE subprocess (lerobot and torch are imported
# once, ~12 s each on this machine, instead of once per type).
TRAIN = """
import json, sys
from lerobot.scripts import lerobot_train
for argv in json.loads(sys.argv[1]):
    sys.argv = ["lerobot-train", *argv]
    lerobot_train.main()
"""


def train_args(root: Path, policy_type: str, out: Path, *flags: str) -> list[str]:
    return [f"--dataset.repo_id=local/{root.name}", f"--dataset.root={root}", "--dataset.video_backend=pyav",
            f"--policy.type={policy_type}", "--policy.device=cpu", "--policy.push_to_hub=false", *flags,
            "--steps=3", "--save_freq=3", "--log_freq=1", "--batch_size=2", "--num_workers=0", f"--output_dir={out}"]


def subprocess_env() -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}


@pytest.fixture(scope="module")
def checkpoints(user_dataset, augmented, tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("train")
    commands = [train_args(augmented if on_asor else user_dataset, policy_type, out / policy_type, *flags)
                for policy_type, (on_asor, flags) in TINY.items()]
    result = subprocess.run([sys.executable, "-c", TRAIN, json.dumps(commands)], capture_output=True, text=True,
                            timeout=600, cwd=REPO, env=subprocess_env(), check=False)
    assert result.returncode == 0, result.stderr[-4000:]
    return {t: out / t / "checkpoints" / "last" / "pretrained_model" for t in TINY}


# ---------------------------------------------------------------------------------------- a user's env


class CubeEnv(gym.Env):
    """The user's robot as a gymnasium env: lerobot's env keys (``pixels/front``, ``agent_pos``),
    which ``preprocess_observation`` turns into the dataset's ``observation.images.front`` and
    ``observation.state``, and a ``task_description``."""

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(self, task: str):
        self.task_description = self.task = task
        self.observation_space = gym.spaces.Dict({
            "pixels": gym.spaces.Dict({"front": gym.spaces.Box(0, 255, (SIZE, SIZE, 3), np.uint8)}),
            "agent_pos": gym.spaces.Box(-np.inf, np.inf, (14,), np.float32),
        })
        self.action_space = gym.spaces.Box(-np.inf, np.inf, (4,), np.float32)
        self.t = 0

    def _observation(self) -> dict:
        state = np.concatenate([np.full(7, 0.1 * self.t), np.zeros(7)]).astype(np.float32)
        return {"pixels": {"front": cube_frame(self.t, cube=True)}, "agent_pos": state}

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return self._observation(), {}

    def step(self, action):
        assert action.shape == (4,) and np.isfinite(action).all()
        self.t += 1
        return self._observation(), 0.0, False, False, {"is_success": False}

    def render(self):
        return cube_frame(self.t, cube=True)


def user_env(tasks: list[str], steps: int) -> gym.vector.SyncVectorEnv:
    return gym.vector.SyncVectorEnv([lambda task=task: gym.wrappers.TimeLimit(CubeEnv(task), steps) for task in tasks])


def rollout_in_user_env(checkpoint: Path, tasks: list[str], steps: int = 3) -> dict:
    """lerobot-eval's own ``rollout`` (preprocess_observation, the task, the env's and the policy's
    processors, ``select_action``) with the checkpoint loaded back by ``from_pretrained``."""
    from lerobot.configs import PreTrainedConfig
    from lerobot.policies import make_pre_post_processors
    from lerobot.policies.factory import get_policy_class
    from lerobot.processor import PolicyProcessorPipeline
    from lerobot.scripts.lerobot_eval import rollout
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    config = PreTrainedConfig.from_pretrained(checkpoint)
    policy = get_policy_class(config.type).from_pretrained(checkpoint)
    pre, post = make_pre_post_processors(config, pretrained_path=str(checkpoint))
    env = user_env(tasks, steps)
    try:
        return rollout(env, policy, PolicyProcessorPipeline(steps=[]), PolicyProcessorPipeline(steps=[]), pre, post)
    finally:
        env.close()


# ---------------------------------------------------------------------------------------- tests


def test_every_image_policy_trains_on_it_and_runs_in_the_users_env(checkpoints, caplog):
    for policy_type, checkpoint in checkpoints.items():
        saved = json.loads((checkpoint / "config.json").read_text())
        assert saved["type"] == policy_type
        assert json.loads((checkpoint.parent / "training_state" / "training_step.json").read_text())["step"] == 3
        assert saved["shared_state_action_range"] is False  # 14-d state, 4-d action: other joints
        if policy_type != "fcvn" and policy_type != "rvlnbert":
            assert saved["camera_key"] == CAMERA and saved["task_code"] == "task_index"
            assert saved["task_vocabulary"] == list(TASKS) and saved["residual_action"] is False
        # "lift the cube" is no training task: a task code takes the code of the most similar one
        result = rollout_in_user_env(checkpoint, ["pick up the cube", "lift the cube"])
        actions = result["action"]
        assert actions.shape == (2, 3, 4) and torch.isfinite(actions).all(), policy_type
    saved = {t: json.loads((c / "config.json").read_text()) for t, c in checkpoints.items()}
    assert saved["tfa"]["teacher"] == "learned"  # the box teacher needs detections
    assert saved["asor_ea"]["target_label_sizes"] == [8, 5]  # observation.asor_target: ASOR's 8 objects, 5 colours
    assert f"{CAMERA}_asor_eac" in saved["asor_ea"]["input_features"]  # training-only streams, never the camera
    assert "task 'lift the cube' is not one of the 2 training tasks" in caplog.text  # the VAE-GAN types' warning


@pytest.mark.parametrize(("policy_type", "flags", "what"), [
    ("languagepolicies", [], "languagepolicies"),
    ("fcvn", ["--policy.conditioning=attention"], "fcvn --policy.conditioning=attention"),
])
def test_detection_policies_stop_before_training_with_one_last_line(user_dataset, tmp_path, policy_type, flags, what):
    out = tmp_path / "train"
    result = subprocess.run([str(BIN / "lerobot-train"), *train_args(user_dataset, policy_type, out, *flags)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300, cwd=REPO,
                            env=subprocess_env(), check=False)
    lines = [line for line in result.stdout.splitlines() if line.strip()]
    assert result.returncode != 0
    assert lines[-1] == f"ValueError: {missing_detections_message(what)}", result.stdout[-3000:]
    assert "observation.objects" in lines[-1] and "float32[30]" in lines[-1] and "lerobot-lang build sim" in lines[-1]
    assert not (out / "checkpoints").exists()


def test_shared_min_max_range_only_when_state_and_action_name_the_same_joints():
    same = {OBS_STATE: {"names": ["j1", "j2"]}, ACTION: {"names": ["j1", "j2"]}}
    assert same_joint_names(same) is True
    assert same_joint_names({OBS_STATE: {"names": ["j2", "j1"]}, ACTION: {"names": ["j1", "j2"]}}) is False
    assert same_joint_names({OBS_STATE: {"names": STATE_NAMES}, ACTION: {"names": ACTION_NAMES}}) is False
    assert same_joint_names({OBS_STATE: {"names": None}, ACTION: {"names": ACTION_NAMES}}) is None
    stats = {OBS_STATE: {"min": np.zeros(14), "max": np.ones(14)}, ACTION: {"min": -np.ones(4), "max": np.full(4, 3.0)}}
    separate = lp_minmax_stats(stats, 0.05, shared=False)
    assert np.allclose(separate[OBS_STATE]["max"], 1.0) and np.allclose(separate[ACTION]["min"], -1.0)
    square = {OBS_STATE: {"min": np.zeros(2), "max": np.array([1.0, 0.01])},
              ACTION: {"min": np.array([-1.0, 0.0]), "max": np.array([0.5, 0.01])}}
    shared = lp_minmax_stats(square, 0.05)
    assert np.allclose(shared[OBS_STATE]["min"], shared[ACTION]["min"]) and np.allclose(shared[ACTION]["max"][0], 1.0)


def test_the_camera_is_never_an_asor_stream():
    cams = [f"{CAMERA}_asor_da", CAMERA, "observation.images.wrist"]
    assert pick_camera(cams) == CAMERA and pick_camera(cams, "observation.images.wrist") == "observation.images.wrist"
    assert pick_camera([f"{CAMERA}_asor_e"]) is None


def test_explicit_detection_options_fail_at_validation_with_what_to_use_instead():
    from lerobot.configs import FeatureType, PolicyFeature

    from lerobot_lang.policies.tfa import TFAConfig
    from lerobot_lang.policies.vaegan_mdn import VaeGanMdnConfig

    features = {CAMERA: PolicyFeature(type=FeatureType.VISUAL, shape=(3, SIZE, SIZE)),
                OBS_STATE: PolicyFeature(type=FeatureType.STATE, shape=(14,))}
    actions = {ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(4,))}
    with pytest.raises(ValueError, match=r"use --policy\.teacher=learned$"):
        TFAConfig(input_features=dict(features), output_features=dict(actions), device="cpu",
                  teacher="box").validate_features()
    with pytest.raises(ValueError, match=r"needs the detections feature 'observation.objects'.*task_code=task_index"):
        VaeGanMdnConfig(input_features=dict(features), output_features=dict(actions), device="cpu",
                        task_code="parse").validate_features()
    with pytest.raises(ValueError, match="residual_action=true .* name the same joints"):
        VaeGanMdnConfig(input_features=dict(features), output_features=dict(actions), device="cpu",
                        residual_action=True).validate_features()
    config = VaeGanMdnConfig(input_features=dict(features), output_features=dict(actions), device="cpu")
    config.validate_features()  # by hand, without names: 14 != 4, so separate ranges and no residual
    assert (config.camera_key, config.task_code, config.shared_state_action_range, config.residual_action) == (
        CAMERA, "task_index", False, False)


def test_an_unseen_sentence_takes_the_nearest_training_task():
    from lerobot_lang.policies.common.vaegan.task_codes import TaskVocabulary

    vocabulary = TaskVocabulary(list(TASKS))
    assert vocabulary.indices(["push the cube to the left", "pick up the cube", "lift up the cube",
                               "push it to the left"]).tolist() == [1, 0, 0, 1]
    assert vocabulary.one_hot([""]).tolist() == [[1.0, 0.0]]  # no token at all (an env without a task): task 0
