"""ASOR synthetic clutter for any LeRobot v3 dataset (``lerobot-lang augment asor``).

Abolghasemi, "Task Focused Robotic Imitation Learning", ch. 5 (Fig. 5.1): from demonstrations O_D
recorded without clutter, ASOR builds O_DA (O_D + synthetic clutter), O_E (robot only), O_EA
(O_E + a synthetic target) and O_EAC (O_EA + synthetic clutter), and trains the vision to accept
the synthetic objects as real (eqs. 5.1-5.10). This module writes those streams, for camera
``observation.images.<cam>``, as new image features of a copy of the dataset:

    observation.images.<cam>_asor_da    O_DA: the demo frame + 1-2 synthetic distractors
    observation.images.<cam>_asor_e     O_E: the robot alone (sim render, or a user's empty-table frames)
    observation.images.<cam>_asor_ea    O_EA: O_E + the synthetic target
    observation.images.<cam>_asor_eac   O_EAC: O_E + the target + the same distractors as O_DA
    observation.asor_target             int64 (2,): [object label, colour label] of the target sprite

The distractors (ASOR's ``mix_image``: 1-2 of the non-target objects, distinct cells) and the
target's cell are drawn once per episode from ``SeedSequence([seed, episode])``, so the clutter is
the same over an episode (ASOR's ``apply_previous``) and the output depends only on the seed. The
label names, sprite source, seed and every episode's placements are in the sidecar's ``asor.json`` (:mod:`lerobot_lang.sidecar`).

The copy is made by lerobot's ``dataset_tools.add_features`` (the source's frames, videos, language
columns and stats are kept as they are; the streams are lossless PNG ``image`` features); the stats
of the new features come from lerobot's ``compute_stats`` functions, per episode into
``meta/episodes`` (``stats/<key>/<stat>`` columns, as lerobot writes them: lerobot-edit-dataset's
delete_episodes, split and merge re-aggregate ``stats.json`` from those rows) and aggregated into
``meta/stats.json``. The output is built in a
hidden folder next to OUT and renamed to OUT when complete (the shared writer's atomic output).
"""

from __future__ import annotations

import contextlib
import json
import shlex
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from tqdm import tqdm

from lerobot_lang import sidecar
from lerobot_lang.augment.compositing import (
    Placement,
    composite,
    draw_placements,
    prepare_pastes,
)
from lerobot_lang.augment.sprites import SpriteError, SpriteLibrary, load_sprite_folder
from lerobot_lang.errors import InputError
from lerobot_lang.publish import prepare_output, publish, workspace_for

IMAGE_PREFIX = "observation.images."
STREAMS = ("da", "e", "ea", "eac")
TARGET_FEATURE = "observation.asor_target"
SIM_SPRITES = "sim"
DISTRACTOR_RANGE = (1, 3)  # ASOR's mix_image: 1-2 distractors (numpy's integers excludes the high end)
EMPTY_MATCHES = ("state", "time")


class AsorInputError(InputError):
    """Bad input for the converter; nothing has been written."""


def stream_feature(camera_key: str, stream: str) -> str:
    """The feature name of an ASOR stream of a camera: ``observation.images.<cam>_asor_<stream>``."""
    return f"{camera_key}_asor_{stream}"


@dataclass
class EpisodeDraw:
    """What is pasted into one episode: the target and the distractors (library indices) and where."""

    target: int
    distractors: list[int]
    placements: list[Placement]  # the target's first

    @property
    def target_placement(self) -> list[Placement]:
        return self.placements[:1]

    @property
    def distractor_placements(self) -> list[Placement]:
        return self.placements[1:]


@dataclass
class AsorReport:
    """What a conversion produced."""

    out: Path
    camera: str
    episodes: int
    frames: int
    features: list[str] = field(default_factory=list)

    def summary(self) -> str:
        return (f"wrote {self.episodes} episodes ({self.frames} frames) with ASOR streams of {self.camera} to "
                f"{self.out}: {', '.join(self.features)}")


# ---------------------------------------------------------------- public API


def augment_asor(
    root: Path,
    out: Path,
    *,
    sprites: str | Path = SIM_SPRITES,
    camera: str | None = None,
    seed: int = 0,
    empty_episodes: Sequence[int] = (),
    empty_match: str | None = None,
    overwrite: bool = False,
    repo_id: str | None = None,
    command: str | None = None,
) -> AsorReport:
    """Write a copy of the LeRobot dataset ``root`` with the ASOR streams of ``camera`` to ``out``.

    ``sprites`` is ``"sim"`` (segmentation renders; needs a ``lerobot-lang build sim`` dataset) or a
    folder of ASOR-style RGBA cut-outs. O_E comes from ``empty_episodes`` (frames matched by
    ``empty_match``: nearest ``observation.state``, or time-aligned) or, for a sim dataset without
    them, from sim renders of the recorded arm states. Raises :class:`AsorInputError` before anything
    is written.
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = Path(root).expanduser().resolve()
    source_repo_id = _source_repo_id(root)
    try:
        out = prepare_output(Path(out), overwrite)
    except FileExistsError as error:
        raise AsorInputError(error) from error
    if out == root:
        raise AsorInputError(f"--out {out} is the input dataset; write the augmented copy elsewhere")
    dataset = LeRobotDataset(source_repo_id, root=root, video_backend="pyav")
    camera = _check_camera(dataset, camera)
    frame_hw = tuple(int(n) for n in dataset.meta.features[camera]["shape"][:2])
    sim_entries = _sim_entries(root)
    library = _load_library(sprites, sim_entries, camera, frame_hw)
    empty = _empty_source(dataset, camera, sim_entries, empty_episodes, empty_match)
    new_features = [stream_feature(camera, s) for s in STREAMS]
    clash = [key for key in [*new_features, TARGET_FEATURE] if key in dataset.meta.features]
    if clash:
        raise AsorInputError(f"{root}: the dataset already has {clash}; augment the dataset they were made from")
    _check_row_order(root, dataset.meta.total_frames)

    with workspace_for(out) as workspace:
        draws, stats = _write_streams(dataset, camera, frame_hw, library, empty, sim_entries, seed, workspace)
        _copy_with_features(dataset, camera, frame_hw, workspace, repo_id or f"local/{out.name}")
        copy = workspace / "dataset"
        _add_episode_stats(copy, stats)
        _merge_stats(copy, stats)
        _write_sidecar(root, copy, camera, library, empty, seed, draws, command)
        publish(copy, out, workspace, overwrite)
    return AsorReport(out, camera, dataset.meta.total_episodes, dataset.meta.total_frames,
                      [*new_features, TARGET_FEATURE])


def read_asor_info(root: Path) -> dict:
    """The ``asor.json`` sidecar file of an augmented dataset (what was drawn)."""
    return sidecar.read_asor(root)


# ---------------------------------------------------------------- inputs


def _source_repo_id(root: Path) -> str:
    if not (root / "meta" / "info.json").is_file():
        raise AsorInputError(f"{root} is not a LeRobot dataset (no meta/info.json)")
    return sidecar.repo_id(root)


def _check_camera(dataset, camera: str | None) -> str:
    cameras = list(dataset.meta.camera_keys)
    if not cameras:
        raise AsorInputError(f"{dataset.root}: the dataset has no camera (image or video feature)")
    if camera is None:
        return cameras[0]
    if camera not in cameras and f"{IMAGE_PREFIX}{camera}" in cameras:
        return f"{IMAGE_PREFIX}{camera}"
    if camera not in cameras:
        raise AsorInputError(f"--camera {camera!r} is not a camera of {dataset.root}; it has {', '.join(cameras)}")
    return camera


def _sim_entries(root: Path) -> list[dict] | None:
    """The sidecar task specs of a ``lerobot-lang build sim`` dataset, else None."""
    if sidecar.builder(root) != "sim":
        return None
    return sidecar.read_episode_entries_or_none(root)


def _load_library(sprites: str | Path, sim_entries: list[dict] | None, camera: str, frame_hw) -> SpriteLibrary:
    if str(sprites) == SIM_SPRITES:
        if sim_entries is None:
            raise AsorInputError("--sprites sim needs a dataset built by 'lerobot-lang build sim' "
                                 f"({sidecar.BUILD_FILE} with builder 'sim'); pass a sprite folder instead")
        from lerobot_lang.augment.sim_render import render_sim_sprites, sim_camera

        print(f"rendering the sim's sprite library ({camera}, {frame_hw[0]}x{frame_hw[1]}) ...", flush=True)
        return render_sim_sprites(sim_camera(camera), frame_hw)
    try:
        return load_sprite_folder(Path(sprites), frame_hw)
    except SpriteError as error:
        raise AsorInputError(error) from error


@dataclass
class EmptySource:
    """Where O_E comes from: sim renders, or frames of the named empty-table episodes."""

    kind: str  # "sim" | "episodes"
    episodes: list[int] = field(default_factory=list)
    match: str | None = None
    frames: np.ndarray | None = None  # (N, H, W, 3) frames of the empty episodes
    states: np.ndarray | None = None  # (N, d) their observation.state, for matching by state
    lengths: list[int] = field(default_factory=list)

    def to_dict(self) -> dict:
        return {"source": self.kind, "episodes": self.episodes, "match": self.match}


def _empty_source(dataset, camera: str, sim_entries, empty_episodes: Sequence[int], match: str | None) -> EmptySource:
    total = dataset.meta.total_episodes
    if not empty_episodes:
        if match is not None:
            raise AsorInputError("--empty-match needs --empty-episode")
        if sim_entries is None:
            raise AsorInputError(f"{dataset.root} is not a 'lerobot-lang build sim' dataset, so O_E (robot-only frames) "
                                 "cannot be rendered: name empty-table episodes with --empty-episode I")
        if "observation.state" not in dataset.meta.features:
            raise AsorInputError(f"{dataset.root}: the sim's O_E renders need observation.state (joint angles)")
        return EmptySource("sim")
    bad = [i for i in empty_episodes if not 0 <= i < total]
    if bad:
        raise AsorInputError(f"--empty-episode {bad[0]} is out of range: {dataset.root} has episodes 0..{total - 1}")
    has_state = "observation.state" in dataset.meta.features
    if match is None:
        match = "state" if has_state else "time"
    if match not in EMPTY_MATCHES:
        raise AsorInputError(f"--empty-match must be one of {', '.join(EMPTY_MATCHES)}, got {match!r}")
    if match == "state" and not has_state:
        raise AsorInputError(f"--empty-match state: {dataset.root} has no observation.state; use --empty-match time")
    episodes = sorted(dict.fromkeys(int(i) for i in empty_episodes))
    frames = [_camera_frames(dataset, camera, i) for i in episodes]
    states = np.concatenate([_episode_states(dataset, i) for i in episodes]) if match == "state" else None
    return EmptySource("episodes", episodes, match, np.concatenate(frames), states, [len(f) for f in frames])


def _check_row_order(root: Path, total_frames: int) -> None:
    """``add_features`` pairs values with rows in data-file order: that order must be the global index."""
    files = sorted((root / "data").glob("*/*.parquet"))
    index = np.concatenate([pq.read_table(path, columns=["index"])["index"].to_numpy() for path in files])
    if not np.array_equal(index, np.arange(total_frames)):
        raise AsorInputError(f"{root}: data rows are not stored in index order 0..{total_frames - 1}; "
                             "rewrite the dataset (e.g. lerobot-edit-dataset merge) before augmenting it")


# ---------------------------------------------------------------- frames


def _episode_range(dataset, episode: int) -> tuple[int, int]:
    ep = dataset.meta.episodes[episode]
    return int(ep["dataset_from_index"]), int(ep["dataset_to_index"])


def _episode_column(dataset, episode: int, key: str) -> list:
    start, stop = _episode_range(dataset, episode)
    return dataset.hf_dataset.with_format(None).select_columns(key)[start:stop][key]


def _episode_states(dataset, episode: int) -> np.ndarray:
    return np.asarray(_episode_column(dataset, episode, "observation.state"), dtype=np.float32)


def _camera_frames(dataset, camera: str, episode: int) -> np.ndarray:
    """All frames of one episode's camera as (T, H, W, 3) uint8, decoded in one pass."""
    if camera in dataset.meta.video_keys:
        from lerobot.datasets.video_utils import decode_video_frames

        ep = dataset.meta.episodes[episode]
        timestamps = _episode_column(dataset, episode, "timestamp")
        shift = float(ep[f"videos/{camera}/from_timestamp"])
        frames = decode_video_frames(dataset.root / dataset.meta.get_video_file_path(episode, camera),
                                     [shift + float(t) for t in timestamps], dataset.tolerance_s, "pyav",
                                     return_uint8=True)
        return frames.permute(0, 2, 3, 1).numpy()
    return np.stack([np.asarray(image.convert("RGB")) for image in _episode_column(dataset, episode, camera)])


def _empty_frames(dataset, camera: str, episode: int, empty: EmptySource, sim_entries, frame_hw) -> np.ndarray:
    """O_E of one episode."""
    if empty.kind == "sim":
        from lerobot_lang.augment.sim_render import render_empty_frames, sim_camera

        return render_empty_frames(sim_entries[episode]["spec"], _episode_states(dataset, episode), sim_camera(camera),
                                   frame_hw)
    start, stop = _episode_range(dataset, episode)
    if empty.match == "state":
        states = _episode_states(dataset, episode)
        distances = ((states[:, None, :] - empty.states[None, :, :]) ** 2).sum(axis=2)
        return empty.frames[np.argmin(distances, axis=1)]
    # time-aligned: the same fraction of the way through the first empty episode
    t = np.linspace(0, empty.lengths[0] - 1, stop - start).round().astype(int)
    return empty.frames[t]


# ---------------------------------------------------------------- drawing + compositing


def draw_episode(rng: np.random.Generator, library: SpriteLibrary, target: int | None) -> EpisodeDraw:
    """The target (drawn if None), 1-2 distractors from the objects that differ from it, and their cells."""
    if target is None:
        target = int(rng.integers(len(library.objects)))
    pool = [k for k in range(len(library.objects)) if library.labels(k) != library.labels(target)]
    count = min(int(rng.integers(*DISTRACTOR_RANGE)), len(pool))
    distractors = [int(k) for k in rng.choice(pool, size=count, replace=False)]
    return EpisodeDraw(target, distractors, draw_placements(rng, [target, *distractors]))


def _episode_target(library: SpriteLibrary, sim_entries, episode: int) -> int | None:
    """The sim episode's own target object when the sprites are the sim's, else None (drawn)."""
    target = sim_entries[episode]["spec"].get("target") if library.source == SIM_SPRITES else None
    if target is None:
        return None
    from lerobot_lang.augment.sim_render import object_spec_of, sprite_labels

    return library.index_of(*sprite_labels(object_spec_of(target)))


def episode_streams(demo: np.ndarray, empty: np.ndarray, library: SpriteLibrary, draw: EpisodeDraw, frame_hw,
                    out: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """O_DA, O_E, O_EA, O_EAC of one episode, each (T, H, W, 3) uint8 (the target is pasted last),
    written into ``out`` (stream -> array) when given."""
    out = out or {}
    clutter = prepare_pastes(library, draw.distractor_placements, frame_hw)  # each sprite warped once
    target = prepare_pastes(library, draw.target_placement, frame_hw)
    return {"da": composite(demo, clutter, out.get("da")), "e": composite(empty, [], out.get("e")),
            "ea": composite(empty, target, out.get("ea")), "eac": composite(empty, clutter + target, out.get("eac"))}


def _write_streams(dataset, camera, frame_hw, library, empty, sim_entries, seed, workspace: Path):
    """Composite every episode into memory-mapped arrays (one per stream); return the draws and stats."""
    from lerobot.datasets.compute_stats import (
        DEFAULT_QUANTILES,
        get_feature_stats,
        sample_indices,
    )

    total = dataset.meta.total_frames
    arrays = {s: np.lib.format.open_memmap(workspace / f"{s}.npy", mode="w+", dtype=np.uint8, shape=(total, *frame_hw, 3))
              for s in STREAMS}
    targets = np.lib.format.open_memmap(workspace / "target.npy", mode="w+", dtype=np.int64, shape=(total, 2))
    draws, episode_stats = [], []
    for episode in tqdm(range(dataset.meta.total_episodes), desc="asor", unit="ep"):
        rng = np.random.default_rng(np.random.SeedSequence([seed, episode]))
        draw = draw_episode(rng, library, _episode_target(library, sim_entries, episode))
        start, stop = _episode_range(dataset, episode)
        streams = episode_streams(_camera_frames(dataset, camera, episode),
                                  _empty_frames(dataset, camera, episode, empty, sim_entries, frame_hw),
                                  library, draw, frame_hw, out={s: arrays[s][start:stop] for s in STREAMS})
        stats = {}
        for name, frames in streams.items():
            sampled = frames[sample_indices(len(frames))].transpose(0, 3, 1, 2)
            image_stats = get_feature_stats(sampled, axis=(0, 2, 3), keepdims=True, quantile_list=DEFAULT_QUANTILES)
            stats[stream_feature(camera, name)] = {k: v if k == "count" else np.squeeze(v / 255.0, axis=0)
                                                   for k, v in image_stats.items()}
        targets[start:stop] = library.labels(draw.target)
        stats[TARGET_FEATURE] = get_feature_stats(targets[start:stop].astype(np.float64), axis=0, keepdims=False,
                                                  quantile_list=DEFAULT_QUANTILES)
        episode_stats.append(stats)
        draws.append(draw)
    return draws, episode_stats


# ---------------------------------------------------------------- output


def _copy_with_features(dataset, camera: str, frame_hw, workspace: Path, repo_id: str) -> None:
    """lerobot's add_features: the source copied to ``workspace/dataset`` with the streams as image features."""
    from lerobot.datasets.dataset_tools import add_features

    from lerobot_lang.image_embedding import skip_no_op_image_embedding

    image = {"dtype": "image", "shape": (*frame_hw, 3), "names": ["height", "width", "channels"]}
    features = {stream_feature(camera, s): (np.load(workspace / f"{s}.npy", mmap_mode="r"), dict(image)) for s in STREAMS}
    features[TARGET_FEATURE] = (np.load(workspace / "target.npy"), {"dtype": "int64", "shape": (2,),
                                                                    "names": ["object", "color"]})
    with _quiet_copy(), skip_no_op_image_embedding():  # the streams are encoded by from_dict: nothing to embed
        add_features(dataset, features, output_dir=workspace / "dataset", repo_id=repo_id)
    _keep_info_keys(dataset.root, workspace / "dataset", ("tools",))


def _keep_info_keys(source: Path, copy: Path, keys: Sequence[str]) -> None:
    """Carry info.json keys that lerobot's metadata rewrite drops (the language ``tools`` list)."""
    info_path = copy / "meta" / "info.json"
    source_info = json.loads((source / "meta" / "info.json").read_text(encoding="utf-8"))
    info = json.loads(info_path.read_text(encoding="utf-8"))
    kept = {key: source_info[key] for key in keys if key in source_info and key not in info}
    if kept:
        info_path.write_text(json.dumps({**info, **kept}, indent=4) + "\n", encoding="utf-8")


def _add_episode_stats(copy: Path, episode_stats: list[dict]) -> None:
    """The new features' per-episode stats as ``stats/<key>/<stat>`` columns of ``meta/episodes``
    (``add_features`` copies the source's rows, which lack them)."""
    import pyarrow as pa

    for path in sorted((copy / "meta" / "episodes").glob("*/*.parquet")):
        table = pq.read_table(path)
        columns: dict[str, list] = {}
        for episode in table.column("episode_index").to_pylist():
            for key, stats in episode_stats[episode].items():
                for name, value in stats.items():
                    columns.setdefault(f"stats/{key}/{name}", []).append(np.asarray(value).tolist())
        for name, values in columns.items():
            table = table.append_column(name, pa.array(values))
        pq.write_table(table, path, compression="snappy")


def _merge_stats(copy: Path, episode_stats: list[dict]) -> None:
    """Aggregate the new features' per-episode stats (lerobot's aggregate_stats) into meta/stats.json."""
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.io_utils import load_stats, write_stats

    stats = load_stats(copy) or {}
    write_stats({**stats, **aggregate_stats(episode_stats)}, copy)


def _write_sidecar(root: Path, copy: Path, camera: str, library: SpriteLibrary, empty: EmptySource, seed: int,
                   draws: list[EpisodeDraw], command: str | None) -> None:
    """Copy the source's sidecar (lerobot's tools do not) and add what was drawn (``asor.json``)."""
    sidecar.copy_sidecar(root, copy)
    info = {
        "command": command or shlex.join(["augment_asor", str(root)]),
        "source_root": str(root),
        "camera": camera,
        "seed": seed,
        "features": {s: stream_feature(camera, s) for s in STREAMS} | {"target": TARGET_FEATURE},
        "labels": {"object": library.object_names, "color": library.color_names},
        "sprites": {"source": library.source,
                    "objects": [{"index": k, "name": o.name, "object": o.object_name, "color": o.color_name,
                                 "labels": list(library.labels(k))} for k, o in enumerate(library.objects)]},
        "empty": empty.to_dict(),
        "episodes": [{"episode_index": i, "target": d.target, "target_labels": list(library.labels(d.target)),
                      "distractors": d.distractors, "placements": [p.to_dict() for p in d.placements]}
                     for i, d in enumerate(draws)],
    }
    sidecar.write_asor(copy, info)


@contextlib.contextmanager
def _quiet_copy() -> Iterator[None]:
    """While lerobot's tools copy the data: hide ``datasets``' per-file Map bars (the torchcodec
    probe that ``add_features`` triggers is shortened by :mod:`lerobot_lang.video_backend`)."""
    from datasets.utils import logging as datasets_logging

    from lerobot_lang import video_backend

    video_backend.install()
    enabled = datasets_logging.is_progress_bar_enabled()
    datasets_logging.disable_progress_bar()
    try:
        yield
    finally:
        if enabled:
            datasets_logging.enable_progress_bar()
