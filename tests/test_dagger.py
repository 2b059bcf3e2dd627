"""``lerobot-lang dagger``: rollouts mixed with the scripted expert, labelled by it, aggregated and trained on."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from safetensors.torch import load_file

from dataset_builders.dagger import (
    DaggerConfig,
    DaggerInputError,
    _training_data,
    run_dagger,
)
from dataset_builders.sim import build_sim
from lerobot_lang.augment.asor import STREAMS, TARGET_FEATURE, stream_feature
from lerobot_lang.envs.episode import ACTOR_EXPERT, ACTOR_FEATURE, ACTOR_POLICY
from lerobot_lang.envs.rollout import collect_episode

BIN = Path(sys.executable).parent
CONFIGS = Path(__file__).resolve().parents[1] / "configs" / "train"
ENV = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}


class HoldStill:
    """A learner that commands the joints it measures: it never moves."""

    resets = calls = 0

    def reset(self):
        self.resets += 1

    def __call__(self, frame, sentence):
        assert set(frame) == {"observation.state", "observation.objects"} and sentence
        self.calls += 1
        return np.asarray(frame["observation.state"], dtype=np.float32)


def test_the_learner_sees_every_frame_also_where_the_expert_acts():
    """A stateful policy (FCVN's frame pair, an action chunk, a recurrent state) must follow each step."""
    learner = HoldStill()
    record = collect_episode("pick", 5, camera_size=(32, 32), cameras=(), learner=learner, beta=0.5)
    actors = record.frames[ACTOR_FEATURE]
    assert 0 < (actors == ACTOR_POLICY).sum() < len(actors) and learner.calls == len(actors)


def test_with_beta_one_the_expert_acts_throughout_and_the_demo_is_the_clean_one():
    clean = collect_episode("pick", 5, camera_size=(32, 32), cameras=())
    mixed = collect_episode("pick", 5, camera_size=(32, 32), cameras=(), learner=HoldStill(), beta=1.0)
    assert clean.success and mixed.success
    for key in clean.frames:
        np.testing.assert_array_equal(clean.frames[key], mixed.frames[key])
    assert (clean.frames[ACTOR_FEATURE] == ACTOR_EXPERT).all()


def test_where_the_policy_acts_the_labels_stay_the_experts_correction():
    learner = HoldStill()
    record = collect_episode("pick", 5, camera_size=(32, 32), cameras=(), learner=learner, beta=0.0)
    assert learner.resets == 1 and (record.frames[ACTOR_FEATURE] == ACTOR_POLICY).all()
    assert not record.success  # holding still picks nothing
    state, label = record.frames["observation.state"], record.frames["action"]
    # the expert keeps replanning from where the arm is and asking it to move on towards the cup
    assert record.info["replans"] > 5
    assert (np.abs(label[:, :6] - state[:, :6]).max(axis=1) > 1e-3).mean() > 0.9


@pytest.fixture(scope="module")
def pick_and_policy(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("dagger")
    data = build_sim("pick", 2, 0, tmp / "pick", camera_size=(32, 32), cameras=()).out
    train = [BIN / "lerobot-train", f"--config_path={CONFIGS / 'lp_tabletop_pick.yaml'}", "--dataset.repo_id=local/pick",
             f"--dataset.root={data}", "--steps=20", "--save_freq=20", "--log_freq=10", "--env_eval_freq=0",
             f"--output_dir={tmp / 'train'}"]
    done = subprocess.run([str(a) for a in train], capture_output=True, text=True, env=ENV, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    return data, tmp / "train" / "checkpoints" / "last" / "pretrained_model"


def test_a_dagger_round_yields_a_dataset_lerobots_merge_accepts_with_the_actor_column(pick_and_policy, tmp_path):
    data, policy = pick_and_policy
    cfg = DaggerConfig(policy=policy, root=data, out=tmp_path / "agg", rounds=1, episodes=1, beta=0.5, steps=5,
                       eval_episodes=0, train_args=["--log_freq=5"])
    rows = run_dagger(cfg, log=lambda _: None)
    assert [r["round"] for r in rows] == [0, 1] and 0 < rows[1]["policy_step_share"] < 1
    work = tmp_path / "agg.dagger"
    assert json.loads((work / "progress.json").read_text())["rounds"] == rows and (work / "success.png").is_file()
    trained = Path(rows[1]["checkpoint"])
    assert (trained / "model.safetensors").is_file()
    # resumed, not fine-tuned: the step count goes on and the saved normaliser (LP's widened,
    # state/action-shared range) is the starting checkpoint's, not the aggregate's raw min/max
    assert json.loads((trained.parent / "training_state" / "training_step.json").read_text())["step"] == 20 + 5
    name = "policy_preprocessor_step_3_normalizer_processor.safetensors"
    saved, kept = load_file(policy / name), load_file(trained / name)
    assert saved.keys() == kept.keys() and all(torch.equal(saved[k], kept[k]) for k in saved if not k.endswith("count"))
    out = LeRobotDataset("local/agg", root=tmp_path / "agg")
    assert out.meta.total_episodes == 3 and ACTOR_FEATURE in out.meta.features
    actors = np.asarray(out.hf_dataset.with_format(None)[ACTOR_FEATURE]).reshape(-1)
    episodes = np.asarray(out.hf_dataset.with_format(None)["episode_index"])
    assert (actors[episodes < 2] == ACTOR_EXPERT).all()  # the demos
    assert set(actors[episodes == 2]) == {ACTOR_EXPERT, ACTOR_POLICY}  # the rollout: both acted
    assert subprocess.run([str(BIN / "lerobot-lang"), "check", "--root", str(tmp_path / "agg")], env=ENV, check=False).returncode == 0
    merge = [BIN / "lerobot-edit-dataset", "--new_repo_id=local/merged", f"--new_root={tmp_path / 'merged'}",
             "--operation.type=merge", "--operation.repo_ids=['local/pick', 'local/rollouts']",
             f"--operation.roots=['{data}', '{work / 'round_1' / 'rollouts'}']"]
    done = subprocess.run([str(a) for a in merge], capture_output=True, text=True, env=ENV, timeout=300, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    assert LeRobotDataset("local/merged", root=tmp_path / "merged").meta.total_episodes == 3
    # the same command again resumes after the last complete round: nothing to do
    assert run_dagger(cfg, log=lambda _: None) == rows


def test_a_source_that_is_not_a_sim_build_is_refused_before_anything_is_written(pick_and_policy, tmp_path):
    data, policy = pick_and_policy
    with pytest.raises(DaggerInputError, match="not a LeRobot dataset"):
        run_dagger(DaggerConfig(policy=policy, root=tmp_path / "nothing", out=tmp_path / "out"))
    with pytest.raises(DaggerInputError, match="beta must be in 0..1"):
        run_dagger(DaggerConfig(policy=policy, root=data, out=tmp_path / "out", beta=1.5))
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.dagger").exists()


def test_an_asor_run_trains_each_round_on_the_aggregates_asor_streams(pick_and_policy, tmp_path):
    data, policy = pick_and_policy
    with pytest.raises(DaggerInputError, match="augment must be one of none, asor"):
        run_dagger(DaggerConfig(policy=policy, root=data, out=tmp_path / "out", augment="clutter"))
    aggregate = build_sim("pick", 1, 0, tmp_path / "round_1" / "dataset", camera_size=(32, 32)).out
    cfg = DaggerConfig(policy=policy, root=data, out=tmp_path / "agg", augment="asor")
    assert _training_data(DaggerConfig(policy=policy, root=data, out=tmp_path / "agg"), aggregate, 1) == aggregate
    streams = _training_data(cfg, aggregate, 1)
    assert streams == tmp_path / "round_1" / "dataset_asor"
    features = LeRobotDataset("local/asor", root=streams).meta.features
    camera = "observation.images.top"
    assert {stream_feature(camera, s) for s in STREAMS} | {TARGET_FEATURE, camera} <= set(features)
