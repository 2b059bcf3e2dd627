"""LanguagePolicies' detector (issue 18): targets and decoding agree, it trains, round-trips, and is scored as the seed counts."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from lerobot_lang.detect.evaluation import average_precision, match, score_detector
from lerobot_lang.detect.model import (
    DetectorConfig,
    HeatmapDetector,
    decode,
    load_detector,
    save_detector,
)
from lerobot_lang.detect.training import (
    TrainingSettings,
    augment,
    targets,
    train_detector,
)
from lerobot_lang.errors import InputError

CLI = Path(sys.executable).parent / "lerobot-lang"


def sim_rows(seed: int, size=(64, 64)) -> tuple[np.ndarray, np.ndarray]:
    from lerobot_lang.envs import LangTabletopEnv

    env = LangTabletopEnv("pick", camera_size=size)
    obs, _ = env.reset(seed=seed)
    env.close()
    return obs["pixels"]["top"], obs["objects"].reshape(6, 5)


def test_decoding_perfect_heads_gives_back_the_oracle_rows():
    config = DetectorConfig(image_size=(64, 64))
    rows = torch.from_numpy(np.stack([sim_rows(seed)[1] for seed in (1, 2)]))
    heat, size, offset, mask = targets(rows, config)
    logits = torch.logit(heat.clamp(1e-4, 1 - 1e-4))
    decoded = decode(logits, size, offset, config)
    for truth, found in zip(rows.numpy(), decoded.numpy(), strict=True):
        real = truth[truth[:, 3] > truth[:, 1]]
        assert len(real) >= 3 and int(mask.sum()) >= 6
        correct, hit = match(found[found[:, 3] > found[:, 1]], np.ones(int((found[:, 3] > found[:, 1]).sum())), real)
        assert hit.all() and correct.all()  # every object, its class, IoU >= 0.5
        for t in real:  # and the boxes within a pixel of the oracle's
            near = found[np.argmin(np.abs(found[:, 1:] - t[1:]).sum(1))]
            assert np.abs(near[1:] - t[1:]).max() * 64 <= 1.01


def test_the_flip_moves_boxes_with_the_frame():
    frame, rows = sim_rows(3)
    frames, rows_t = torch.from_numpy(frame[None]), torch.from_numpy(rows[None])
    generator = torch.Generator().manual_seed(0)
    for _ in range(8):
        x, flipped = augment(frames, rows_t, 0.0, generator)
        if not torch.allclose(flipped, rows_t):
            box = rows[rows[:, 3] > rows[:, 1]][0]
            mirrored = flipped[0][(flipped[0, :, 3] > flipped[0, :, 1])][0].numpy()
            assert np.allclose(mirrored[[2, 4]], [1 - box[4], 1 - box[2]]) and torch.allclose(x[0], x[0])
            return
    pytest.fail("no flip in 8 draws")


def test_a_tiny_detector_trains_and_round_trips_through_safetensors(tmp_path):
    from dataset_builders.sim import build_sim

    build_sim("pick", 1, 0, tmp_path / "ds", camera_size=(64, 64))
    settings = TrainingSettings(steps=25, batch_size=8, frame_stride=2)
    summary = train_detector(tmp_path / "ds", tmp_path / "det", settings, progress=False)
    assert summary["steps"] == 25 and summary["frames"] > 10 and summary["final_loss"] < 5.0
    model = load_detector(tmp_path / "det")
    again = HeatmapDetector(DetectorConfig(image_size=(64, 64)))
    again.load_state_dict(model.state_dict())
    frame = torch.from_numpy(sim_rows(5)[0][None])
    assert torch.equal(model.detect(frame), again.eval().detect(frame))
    assert model.detect(frame).shape == (1, 6, 5)
    zero_lr = TrainingSettings(steps=2, batch_size=8, frame_stride=2, lr=0.0)  # --init: the weights carry over
    train_detector(tmp_path / "ds", tmp_path / "det2", zero_lr, progress=False, init=tmp_path / "det")
    continued = load_detector(tmp_path / "det2")
    weights = {k: v for k, v in model.state_dict().items() if "running" not in k and "num_batches" not in k}
    assert all(torch.equal(v, continued.state_dict()[k]) for k, v in weights.items())
    (tmp_path / "det" / "config.json").write_text('{"format": "something else"}')
    with pytest.raises(InputError, match="field 'format'"):
        load_detector(tmp_path / "det")
    with pytest.raises(InputError, match="not a detector folder"):
        load_detector(tmp_path)


def test_the_score_counts_class_and_iou_as_the_seed(monkeypatch):
    truth = np.array([[21, 0.1, 0.1, 0.3, 0.3], [5, 0.5, 0.5, 0.7, 0.7], [0, 0, 0, 0, 0]], dtype=np.float32)
    predicted = np.array([[21, 0.1, 0.1, 0.3, 0.29],   # right class, IoU 0.95
                          [6, 0.5, 0.5, 0.7, 0.7],     # right box, wrong class
                          [5, 0.8, 0.8, 0.9, 0.9]])    # right class, no overlap
    correct, hit = match(predicted, np.array([0.9, 0.8, 0.7]), truth[:2])
    assert correct.tolist() == [True, False, False] and hit.tolist() == [True, False]
    assert average_precision(np.array([True, False, True]), np.array([0.9, 0.8, 0.7]), 2) == pytest.approx(0.8333, abs=1e-3)

    class Fixed(HeatmapDetector):  # heads with no heat; the rows come from the patched decode below
        def forward(self, frames):
            heat = torch.full((len(frames), self.config.n_classes, 16, 16), -9.0)
            return heat, torch.zeros(len(frames), 2, 16, 16), torch.zeros(len(frames), 2, 16, 16)

    rows = torch.tensor(predicted, dtype=torch.float32)[None]
    monkeypatch.setattr("lerobot_lang.detect.evaluation.decode",
                        lambda heat, *_: torch.cat([rows, torch.zeros(1, 3, 5)], 1).repeat(len(heat), 1, 1))
    report = score_detector(Fixed(DetectorConfig()), np.zeros((2, 64, 64, 3), np.uint8), np.stack([truth.ravel()] * 2))
    assert report["objects"] == 4 and report["accuracy"] == 0.5
    assert report["classes"][21]["recall"] == 1.0 and report["classes"][5]["recall"] == 0.0


def test_detect_rejects_bad_input_in_one_line(tmp_path):
    for argv, message in ((["train", "--root", str(tmp_path), "--out", str(tmp_path / "m")], "not a LeRobot dataset"),
                          (["eval", "--model", str(tmp_path), "--out", str(tmp_path / "e"), "--scenes", "1"],
                           "not a detector folder"),
                          (["eval", "--model", str(tmp_path), "--out", str(tmp_path / "e"), "--protocols", "storm"],
                           "unknown protocol")):
        result = subprocess.run([str(CLI), "detect", *argv], capture_output=True, text=True, timeout=120, check=False)
        assert result.returncode == 2 and message in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_annotate_adds_the_rows_to_a_camera_only_dataset_and_it_checks(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_lang.policies.common.constants import OBS_OBJECTS

    root = tmp_path / "camera_only"
    features = {"observation.state": {"dtype": "float32", "shape": (3,), "names": ["a", "b", "c"]},
                "action": {"dtype": "float32", "shape": (3,), "names": ["a", "b", "c"]},
                "observation.images.top": {"dtype": "video", "shape": (64, 64, 3), "names": ["height", "width", "channels"]}}
    dataset = LeRobotDataset.create(repo_id="local/camera_only", fps=10, features=features, root=root, use_videos=True)
    for seed in (1, 2):
        frame = sim_rows(seed)[0]
        for _ in range(3):
            dataset.add_frame({"observation.state": np.zeros(3, np.float32), "action": np.zeros(3, np.float32),
                               "observation.images.top": frame, "task": "pick up the red cup"})
        dataset.save_episode()
    dataset.finalize()
    save_detector(HeatmapDetector(DetectorConfig(image_size=(64, 64), score_threshold=0.0)).eval(), tmp_path / "det")
    out = tmp_path / "annotated"
    result = subprocess.run([str(CLI), "detect", "annotate", "--root", str(root), "--model", str(tmp_path / "det"),
                             "--out", str(out)], capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stderr[-3000:]
    copy = LeRobotDataset("local/annotated", root=out, video_backend="pyav")
    assert tuple(copy.meta.features[OBS_OBJECTS]["shape"]) == (30,) and copy.meta.total_frames == 6
    rows = copy[0][OBS_OBJECTS].reshape(6, 5)
    assert (rows[:, 0] >= 0).all() and (rows[:, 1:] >= 0).all() and (rows[:, 1:] <= 1).all()
    checked = subprocess.run([str(CLI), "check", "--root", str(out)], capture_output=True, text=True, timeout=600, check=False)
    assert checked.returncode == 0, checked.stdout[-2000:] + checked.stderr[-2000:]
    again = subprocess.run([str(CLI), "detect", "annotate", "--root", str(out), "--model", str(tmp_path / "det"),
                            "--out", str(tmp_path / "twice")], capture_output=True, text=True, timeout=600, check=False)
    assert again.returncode == 2 and "--replace" in again.stderr and not (tmp_path / "twice").exists()


def test_the_env_with_a_detector_passes_check_env_and_reads_its_rows(tmp_path):
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env

    from lerobot_lang.envs import GYM_ID
    from lerobot_lang.envs.configs import LangTabletopEnvConfig

    save_detector(HeatmapDetector(DetectorConfig(image_size=(64, 64), score_threshold=0.0)).eval(), tmp_path / "det")
    config = LangTabletopEnvConfig(task="pick", observation_height=64, observation_width=64, detector=str(tmp_path / "det"))
    env = gym.make(GYM_ID, **{k: v for k, v in config.gym_kwargs.items() if k != "max_episode_steps"})
    check_env(env.unwrapped, skip_render_check=False)
    obs, _ = env.reset(seed=4)
    expected = load_detector(tmp_path / "det").detect(torch.from_numpy(obs["pixels"]["top"][None]))[0].reshape(-1)
    assert np.array_equal(obs["objects"], expected.numpy()) and obs["objects"].dtype == np.float32
    assert not np.array_equal(obs["objects"], env.unwrapped.sim.detections("top").reshape(-1))  # not the oracle's
    env.close()
    with pytest.raises(ValueError, match=r"--env.detector must be 'oracle' or a folder"):
        LangTabletopEnvConfig(detector=str(tmp_path))
