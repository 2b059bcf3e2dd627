"""``lerobot-lang augment asor``: ASOR streams on sim and non-sim datasets, determinism, bad sprites."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from PIL import Image

from dataset_builders.sim import build_sim
from lerobot_lang.augment.asor import read_asor_info
from lerobot_lang.augment.sim_render import object_spec_of, sprite_labels
from lerobot_lang.augment.sprites import ASOR_OBJECT_MAP
from lerobot_lang.sidecar import read_episode_entries

ASOR_GRID = Path("/work/shared/fixtures/asor_objects_grid")
STREAM_KEYS = ("da", "e", "ea", "eac")
pytestmark = pytest.mark.skipif(not ASOR_GRID.is_dir(), reason="the ASOR cut-out fixture is not available")


def augment(root: Path, out: Path, capsys, *extra) -> Path:
    code, _, err = run_cli(["augment", "asor", "--root", root, "--out", out, *extra], capsys)
    assert code == 0, err
    return out


def load(root: Path) -> LeRobotDataset:
    return LeRobotDataset(f"local/{root.name}", root=root, video_backend="pyav")


def episode_stream(ds: LeRobotDataset, key: str, episode: int) -> np.ndarray:
    """(T, H, W, 3) uint8 of an image feature over one episode (lossless PNGs)."""
    ep = ds.meta.episodes[episode]
    rows = ds.hf_dataset.with_format(None).select_columns(key)[ep["dataset_from_index"]: ep["dataset_to_index"]][key]
    return np.stack([np.asarray(image) for image in rows])


def data_bytes(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted((root / "data").rglob("*.parquet"))}


@pytest.fixture(scope="module")
def sim_dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sim") / "pick32"
    build_sim(task="pick", episodes=2, seed=0, out=out, camera_size=(32, 32))
    return out


@pytest.fixture(scope="module")
def wrist_dataset(tmp_path_factory) -> Path:
    """A dataset not from our sim: camera 'wrist', 48x64 video, 3-d state; episode 2 is the empty table."""
    root = tmp_path_factory.mktemp("wrist") / "wrist48x64"
    features = {
        "observation.state": {"dtype": "float32", "shape": (3,), "names": ["a", "b", "c"]},
        "action": {"dtype": "float32", "shape": (3,), "names": ["a", "b", "c"]},
        "observation.images.wrist": {"dtype": "video", "shape": (48, 64, 3), "names": ["height", "width", "channels"]},
    }
    ds = LeRobotDataset.create(repo_id="local/wrist48x64", fps=10, features=features, root=root, use_videos=True)
    rng = np.random.default_rng(0)
    for episode, length in enumerate((8, 6, 8)):
        for t in range(length):
            frame = np.full((48, 64, 3), 40 + 20 * episode, np.uint8)
            frame[:, : 8 * t + 8] = 200  # a bar sweeping like an arm
            state = np.array([t, t / 2, 0.0], np.float32)
            ds.add_frame({"observation.state": state, "action": rng.standard_normal(3).astype(np.float32),
                          "observation.images.wrist": frame, "task": "empty table" if episode == 2 else "pick it"})
        ds.save_episode()
    ds.finalize()
    return root


def test_sim_dataset_with_sim_sprites(sim_dataset, tmp_path, capsys):
    out = augment(sim_dataset, tmp_path / "asor", capsys, "--sprites", "sim", "--seed", "1")
    ds = load(out)
    cam = "observation.images.top"
    for stream in STREAM_KEYS:
        assert ds.meta.features[f"{cam}_asor_{stream}"]["shape"] == (32, 32, 3)
        assert ds[0][f"{cam}_asor_{stream}"].shape == (3, 32, 32)
        assert f"{cam}_asor_{stream}" in ds.meta.stats
    assert ds.meta.features["observation.asor_target"]["dtype"] == "int64"
    assert ds[0]["observation.asor_target"].shape == (2,)
    assert ds.meta.total_frames == load(sim_dataset).meta.total_frames
    info, entries = read_asor_info(out), read_episode_entries(out)  # the source sidecar travels along
    for episode in range(2):
        target = object_spec_of(entries[episode]["spec"]["target"])
        object_name, color_name = sprite_labels(target)
        labels = [info["labels"]["object"].index(object_name), info["labels"]["color"].index(color_name)]
        assert info["episodes"][episode]["target_labels"] == labels
        ep = ds.meta.episodes[episode]
        assert ds[ep["dataset_from_index"]]["observation.asor_target"].tolist() == labels
        assert 1 <= len(info["episodes"][episode]["distractors"]) <= 2
        empty, with_target = episode_stream(ds, f"{cam}_asor_e", episode), episode_stream(ds, f"{cam}_asor_ea", episode)
        assert (with_target != empty).any()
        assert_clutter_static(empty, with_target)
        assert_clutter_static(empty, episode_stream(ds, f"{cam}_asor_eac", episode))
    assert info["sprites"]["source"] == "sim" and info["empty"]["source"] == "sim" and info["seed"] == 1


def assert_clutter_static(background: np.ndarray, augmented: np.ndarray) -> None:
    """Where the background is the same in every frame, the augmented frames are too (fixed clutter)."""
    static = (background == background[:1]).all(axis=(0, 3))
    assert static.mean() > 0.5
    assert (augmented[:, static] == augmented[:1, static]).all()


def test_sim_dataset_with_asor_cutouts_is_deterministic(sim_dataset, tmp_path, capsys):
    first = augment(sim_dataset, tmp_path / "a", capsys, "--sprites", ASOR_GRID, "--seed", "3")
    again = augment(sim_dataset, tmp_path / "b", capsys, "--sprites", ASOR_GRID, "--seed", "3")
    other = augment(sim_dataset, tmp_path / "c", capsys, "--sprites", ASOR_GRID, "--seed", "4")
    assert data_bytes(first) == data_bytes(again)
    assert data_bytes(first) != data_bytes(other)
    info = read_asor_info(first)
    assert info["labels"]["object"] == sorted({name for name, _ in ASOR_OBJECT_MAP.values()})
    assert info["empty"]["source"] == "sim"
    ds, source = load(first), load(sim_dataset)
    cam = "observation.images.top"
    for episode in range(2):
        demo, cluttered = episode_stream_video(source, cam, episode), episode_stream(ds, f"{cam}_asor_da", episode)
        assert (np.abs(cluttered.astype(int) - demo) > 30).any()  # a cut-out is pasted on the demo
        changed = np.abs(cluttered.astype(int) - demo).max(axis=3) > 30
        assert (changed == changed[:1]).mean() > 0.95  # in the same place in every frame
        placements = info["episodes"][episode]["placements"]
        assert len({p["cell"] for p in placements}) == len(placements)


def test_skipping_lerobots_no_op_image_embedding_changes_no_cell(sim_dataset, tmp_path, capsys, monkeypatch):
    """add_features' copy runs without lerobot's row-by-row embedding pass (the streams hold their PNG
    bytes already): the data written is the same, cell for cell, with the same features, as with the
    pass (which also leaves a ``fingerprint`` of its map in the file's metadata)."""
    import contextlib
    import json

    import pyarrow.parquet as pq

    from lerobot_lang import image_embedding

    ours = augment(sim_dataset, tmp_path / "ours", capsys, "--sprites", ASOR_GRID, "--seed", "3")
    monkeypatch.setattr(image_embedding, "skip_no_op_image_embedding", contextlib.nullcontext)
    lerobots = augment(sim_dataset, tmp_path / "lerobots", capsys, "--sprites", ASOR_GRID, "--seed", "3")
    assert data_bytes(ours).keys() == data_bytes(lerobots).keys()
    for name in data_bytes(ours):
        mine, theirs = pq.read_table(ours / name), pq.read_table(lerobots / name)
        assert mine.equals(theirs)
        features = [json.loads(t.schema.metadata[b"huggingface"])["info"] for t in (mine, theirs)]
        assert features[0] == features[1]


def episode_stream_video(ds: LeRobotDataset, key: str, episode: int) -> np.ndarray:
    ep = ds.meta.episodes[episode]
    frames = [ds[i][key] for i in range(ep["dataset_from_index"], ep["dataset_to_index"])]
    return (np.stack([f.permute(1, 2, 0).numpy() for f in frames]) * 255).round().astype(np.uint8)


def test_non_sim_dataset_with_an_empty_episode(wrist_dataset, tmp_path, capsys):
    out = augment(wrist_dataset, tmp_path / "asor", capsys, "--sprites", ASOR_GRID, "--camera", "wrist",
                  "--empty-episode", "2")
    ds = load(out)
    cam = "observation.images.wrist"
    assert ds.meta.features[f"{cam}_asor_eac"]["shape"] == (48, 64, 3)
    assert ds[0][f"{cam}_asor_da"].shape == (3, 48, 64)
    source = load(wrist_dataset)
    empty_frames = episode_stream_video(source, cam, 2)
    # nearest by state: frame t of episode 0 (state [t, t/2, 0]) gets frame t of the empty episode
    assert np.array_equal(episode_stream(ds, f"{cam}_asor_e", 0), empty_frames)
    assert np.array_equal(episode_stream(ds, f"{cam}_asor_e", 1), empty_frames[:6])
    info = read_asor_info(out)
    assert info["empty"] == {"source": "episodes", "episodes": [2], "match": "state"}
    assert set(info["labels"]["color"]) == {color for _, color in ASOR_OBJECT_MAP.values()}


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--sprites", "sim"], "--sprites sim needs a dataset built by 'lerobot-lang build sim'"),
        (["--sprites", ASOR_GRID], "name empty-table episodes with --empty-episode"),
        (["--sprites", ASOR_GRID, "--empty-episode", "9"], "--empty-episode 9 is out of range"),
        (["--sprites", ASOR_GRID, "--empty-episode", "2", "--camera", "top"], "is not a camera"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(wrist_dataset, tmp_path, capsys, extra, message):
    code, _, err = run_cli(["augment", "asor", "--root", wrist_dataset, "--out", tmp_path / "out", *extra], capsys)
    assert code == 2 and message in err and err.strip().count("\n") == 0, err
    assert list(tmp_path.iterdir()) == []


def write_sprite_folder(folder: Path, bad: np.ndarray, mode: str) -> Path:
    """Two good ASOR objects plus object 3 whose cell-1 sprite is ``bad``."""
    for obj in ("1", "2"):
        shutil.copytree(ASOR_GRID / obj, folder / obj)
    (folder / "3").mkdir()
    Image.fromarray(bad, mode).save(folder / "3" / "1.png")
    return folder / "3" / "1.png"


@pytest.mark.parametrize(
    ("bad", "mode", "message"),
    [
        (np.full((40, 40, 3), 120, np.uint8), "RGB", "sprite has no alpha channel"),
        (np.zeros((40, 40, 4), np.uint8), "RGBA", "sprite alpha is empty"),
        (np.full((300, 300, 4), 255, np.uint8), "RGBA", "larger than the 48x64 frame"),
    ],
)
def test_bad_sprites_are_one_error_naming_the_file(wrist_dataset, tmp_path, capsys, bad, mode, message):
    bad_file = write_sprite_folder(tmp_path / "sprites", bad, mode)
    out = tmp_path / "out"
    code, _, err = run_cli(["augment", "asor", "--root", wrist_dataset, "--out", out, "--sprites", tmp_path / "sprites",
                            "--empty-episode", "2"], capsys)
    assert code == 2 and message in err and str(bad_file) in err and err.strip().count("\n") == 0, err
    assert not out.exists() and not list(tmp_path.glob(".out.partial-*"))


def test_help_names_the_features(capsys):
    code, out, _ = run_cli(["augment", "asor", "--help"], capsys)
    assert code == 0
    for stream in STREAM_KEYS:
        assert f"observation.images.<cam>_asor_{stream} " in out
    assert "observation.asor_target" in out and "examples:" in out


def test_composite_matches_a_pil_paste_and_is_deterministic():
    """The batched compositor against PIL's ``Image.paste`` (alpha as mask) of the same sprites, frame by
    frame: the same pixels (the brief allows 2 grey levels; the blend is PIL's own rounding), identical
    on a rerun; 11 frames cover a partial chunk, cell 16 with jitter a sprite cut by the frame's edge."""
    from lerobot_lang.augment.asor import draw_episode
    from lerobot_lang.augment.compositing import (
        Placement,
        composite,
        prepare_pastes,
        transformed_sprite,
    )
    from lerobot_lang.augment.sprites import load_sprite_folder

    frame_hw = (64, 64)
    library = load_sprite_folder(ASOR_GRID, frame_hw)
    draw = draw_episode(np.random.default_rng(3), library, None)
    edge = Placement(1, 16, (3, 3), 9, ((5, -3), (0, 0), (-9, 9), (2, 2)))
    placements = [*draw.distractor_placements, *draw.target_placement, edge]
    frames = np.random.default_rng(0).integers(0, 256, (11, *frame_hw, 3), dtype=np.uint8)
    ours = composite(frames, prepare_pastes(library, placements, frame_hw))
    sprites = [transformed_sprite(library.objects[p.object_index].cells[p.cell], p, frame_hw) for p in placements]
    for frame, got in zip(frames, ours, strict=True):
        image = Image.fromarray(frame)
        for rgba, x, y in sprites:
            sprite = Image.fromarray(rgba, "RGBA")
            image.paste(sprite, (x, y), sprite)
        np.testing.assert_array_equal(got, np.asarray(image))
    assert (ours != frames).any()
    out = np.zeros_like(frames)
    assert composite(frames, prepare_pastes(library, placements, frame_hw), out) is out
    np.testing.assert_array_equal(out, ours)
    np.testing.assert_array_equal(composite(frames, []), frames)
