"""Brute-force ERS labels on disk: one atomic ``.npz`` per scene, so generation resumes where it stopped.

Layout of a generation folder::

    <out>/generation.json          config, base seed (a second run must match it)
    <out>/scenes/scene_00000.npz   obstacles, CDGT, ERS, feasible grasps, seconds, ...

The empty-scene table (IK solutions and paths, shared by all scenes of a config) is cached as
``<cache>/empty_<config key>.npz``. Scene i has 1 + (i mod 9) obstacles (the seed's 1-9, balanced)
and the scene seed ``seed + i``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from lerobot_lang.errors import InputError
from lerobot_lang.ers.cdgt import ErsConfig, GraspTable, compute_grasp_table, scene_cdgt
from lerobot_lang.ers.io import atomic_savez, atomic_write_json
from lerobot_lang.ers.scene import OBSTACLE_COUNT, ErsScene, sample_scene


class GenerationMismatch(InputError):
    """An existing generation folder was made with another config or seed."""


@dataclass
class SceneLabel:
    """One scene's brute-force result as stored on disk."""

    index: int
    scene: ErsScene
    cdgt: np.ndarray
    ers: np.ndarray
    seconds: float
    planned: int
    max_empty_cdgt: int

    @property
    def n_obstacles(self) -> int:
        return len(self.scene.obstacles)


def scene_for_index(seed: int, index: int) -> ErsScene:
    n = OBSTACLE_COUNT[0] + index % (OBSTACLE_COUNT[1] - OBSTACLE_COUNT[0] + 1)
    return sample_scene(seed + index, n_obstacles=n)


def label_path(out: Path, index: int) -> Path:
    return Path(out) / "scenes" / f"scene_{index:05d}.npz"


def grasp_table(config: ErsConfig, cache: Path, workers: int = 1, progress=None) -> GraspTable:
    """The cached empty-scene table for ``config`` (computed and stored atomically when missing)."""
    path = Path(cache) / f"empty_{config.key()}.npz"
    if path.is_file():
        table = GraspTable.load(path)
        table.config = config  # same key; only scene_plan_time may differ
        return table
    table = compute_grasp_table(config, workers=workers, progress=progress)
    table.save(path)
    return table


def check_generation(out: Path, config: ErsConfig, seed: int) -> None:
    """Record (or, when resuming, verify) the folder's config and seed."""
    meta_path = Path(out) / "generation.json"
    meta = {"config": asdict(config), "seed": seed}
    if meta_path.is_file():
        found = json.loads(meta_path.read_text())
        if found != meta:
            raise GenerationMismatch(f"{meta_path}: made with {found}, not {meta}; use another --out")
        return
    atomic_write_json(meta_path, meta)


def missing_indices(out: Path, n_scenes: int) -> list[int]:
    return [i for i in range(n_scenes) if not label_path(out, i).is_file()]


_TABLE: GraspTable | None = None


def _init_worker(table_path: str, config: ErsConfig) -> None:
    global _TABLE
    _TABLE = GraspTable.load(table_path)
    _TABLE.config = config


def label_scene(out: Path, seed: int, index: int, table: GraspTable | None = None) -> float:
    """Brute-force one scene and store it atomically; returns its seconds."""
    table = table or _TABLE
    scene = scene_for_index(seed, index)
    result = scene_cdgt(scene, table)
    atomic_savez(label_path(out, index), index=index, seed=scene.seed, obstacles=scene.to_array(), cdgt=result.cdgt,
                 ers=result.ers, feasible=result.feasible, seconds=result.seconds, planned=result.planned,
                 max_empty_cdgt=table.max_cdgt)
    return result.seconds


def _label_job(args) -> float:
    return label_scene(*args)


def generate(out: Path, n_scenes: int, seed: int, config: ErsConfig, cache: Path, workers: int = 1,
             progress: bool = True) -> list[int]:
    """Label scenes 0..n_scenes-1 that are not on disk yet; returns the indices labelled now."""
    from tqdm import tqdm

    out = Path(out)
    check_generation(out, config, seed)
    preload_simulators()
    cache_path = Path(cache) / f"empty_{config.key()}.npz"
    if not cache_path.is_file():
        n_points = config.grid_n**2
        with tqdm(total=n_points, desc="empty scene (IK + paths)", unit="pt", disable=not progress) as bar:
            grasp_table(config, cache, workers=workers, progress=bar.update)
    table = GraspTable.load(cache_path)
    table.config = config  # same key; scene_plan_time may differ from the run that cached the table
    todo = missing_indices(out, n_scenes)
    with tqdm(total=n_scenes, initial=n_scenes - len(todo), desc="scenes (brute force)", unit="scene",
              disable=not progress) as bar:
        if workers <= 1 or len(todo) <= 1:
            for i in todo:
                label_scene(out, seed, i, table)
                bar.update(1)
        else:
            import multiprocessing as mp

            with mp.get_context("fork").Pool(workers, initializer=_init_worker, initargs=(str(cache_path), config)) as pool:
                for _ in pool.imap_unordered(_label_job, [(out, seed, i) for i in todo]):
                    bar.update(1)
    return todo


def preload_simulators() -> None:
    """Import mujoco, ompl and the arm's module (which imports lerobot) before forking workers,
    so that no scene's measured brute-force time includes them."""
    import mujoco  # noqa: F401
    from ompl import geometric  # noqa: F401

    import lerobot_lang.envs.expert  # noqa: F401


def load_labels(out: Path) -> list[SceneLabel]:
    """Every stored scene of a generation folder, by index."""
    labels = []
    for path in sorted((Path(out) / "scenes").glob("scene_*.npz")):
        with np.load(path, allow_pickle=False) as f:
            labels.append(SceneLabel(index=int(f["index"]), scene=ErsScene.from_array(int(f["seed"]), f["obstacles"]),
                                     cdgt=f["cdgt"], ers=f["ers"], seconds=float(f["seconds"]),
                                     planned=int(f["planned"]), max_empty_cdgt=int(f["max_empty_cdgt"])))
    return labels


def cached_empty_ers(config: ErsConfig, cache: Path) -> np.ndarray | None:
    """ERS(p, c, {}) of every grid point from the cached empty-scene table, or None if not cached."""
    path = Path(cache) / f"empty_{config.key()}.npz"
    if not path.is_file():
        return None
    table = GraspTable.load(path)
    return table.cdgt / table.max_cdgt


def load_generation_config(out: Path) -> tuple[ErsConfig, int]:
    meta = json.loads((Path(out) / "generation.json").read_text())
    return ErsConfig.from_dict(meta["config"]), int(meta["seed"])
