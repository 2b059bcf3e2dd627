"""ERS heat maps under the scene (seed 001, Figs. 3.3 and 3.5; blue low, red high) and a rerun recording."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lerobot_lang.ers.cdgt import ErsConfig, GraspTable
from lerobot_lang.ers.dataset import SceneLabel
from lerobot_lang.ers.scene import CUP_HEIGHT, CUP_RADIUS, ErsScene, grid_points

CMAP = "jet"


def ring_profile(ers: np.ndarray, points: np.ndarray, bin_width: float = 0.1) -> dict:
    """Mean empty-scene ERS per distance-to-cup ring, and the radius where it peaks (Fig. 3.3's ring)."""
    r = np.linalg.norm(points, axis=1)
    edges = np.arange(0.0, r.max() + bin_width, bin_width)
    centres, means = [], []
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        inside = (r >= lo) & (r < hi)
        if inside.any():
            centres.append(float((lo + hi) / 2))
            means.append(float(ers[inside].mean()))
    best = points[ers == ers.max()]
    return {"ring_radius_m": centres[int(np.argmax(means))], "ring_centres_m": centres, "ring_mean_ers": means,
            "argmax_radii_m": sorted(float(v) for v in np.linalg.norm(best, axis=1))}


def draw_heatmap(ax, ers: np.ndarray, scene: ErsScene, config: ErsConfig, title: str) -> None:
    """One heat map with the obstacles' footprints, the cup and the argmax point drawn over it."""
    from matplotlib.patches import Circle, Polygon

    n, half = config.grid_n, config.grid_half
    step = 2 * half / max(1, n - 1)
    extent = (-half - step / 2, half + step / 2, -half - step / 2, half + step / 2)
    image = ax.imshow(ers.reshape(n, n), origin="lower", extent=extent, cmap=CMAP, vmin=0.0, vmax=1.0)
    for o in scene.obstacles:
        ax.add_patch(Polygon(o.corners(), closed=True, facecolor="0.55", edgecolor="k", alpha=0.85))
    ax.add_patch(Circle((0, 0), CUP_RADIUS, color="white", ec="k"))
    best = grid_points(n, half)[int(np.argmax(ers))]
    ax.plot(*best, marker="*", color="white", markeredgecolor="k", markersize=14)
    ax.set_title(title)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    return image


def scene_figure(path: Path, label: SceneLabel, config: ErsConfig, estimated: np.ndarray | None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("actual ERS (brute force)", label.ers)] + ([("estimated ERS", estimated)] if estimated is not None else [])
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.6), squeeze=False)
    for ax, (title, values) in zip(axes[0], panels, strict=True):
        image = draw_heatmap(ax, values, label.scene, config, f"scene {label.index}: {title}")
    fig.colorbar(image, ax=axes[0].tolist(), shrink=0.8, label="ERS")
    return _save(fig, path)


def ring_figure(path: Path, table: GraspTable) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ers = table.cdgt / table.max_cdgt
    profile = ring_profile(ers, table.points)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(10.4, 4.6))
    image = draw_heatmap(ax0, ers, ErsScene(seed=0, obstacles=()), table.config, "ERS without obstacles")
    fig.colorbar(image, ax=ax0, shrink=0.8, label="ERS")
    ax1.plot(profile["ring_centres_m"], profile["ring_mean_ers"], marker="o")
    ax1.axvline(profile["ring_radius_m"], color="r", ls="--", label=f"peak {profile['ring_radius_m']:.2f} m")
    ax1.axvline(0.5, color="k", ls=":", label="paper (JACO) 0.5 m")
    ax1.set_xlabel("base distance to the cup (m)")
    ax1.set_ylabel("mean ERS")
    ax1.legend()
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    import io

    import matplotlib.pyplot as plt

    from lerobot_lang.ers.io import atomic_write_bytes

    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return atomic_write_bytes(path, buffer.getvalue())


def write_plots(out: Path, labels: list[SceneLabel], config: ErsConfig, estimator, cache: Path,
                rrd: bool = False) -> list[Path]:
    """ring.png (if the empty-scene table is cached), one PNG per scene, and optionally ers.rrd."""
    from tqdm import tqdm

    from lerobot_lang.ers.io import atomic_write_json

    out = Path(out)
    points = grid_points(config.grid_n, config.grid_half)
    written = []
    table_path = Path(cache) / f"empty_{config.key()}.npz"
    empty_ers = None
    if table_path.is_file():
        table = GraspTable.load(table_path)
        empty_ers = table.cdgt / table.max_cdgt
        written.append(ring_figure(out / "ring.png", table))
        written.append(atomic_write_json(out / "ring.json", ring_profile(table.cdgt / table.max_cdgt, table.points)))
    estimates = {}
    for label in tqdm(labels, desc="plotting", unit="scene"):
        est = None if estimator is None else estimator.estimate(label.scene, points, empty_ers)
        estimates[label.index] = est
        written.append(scene_figure(out / f"scene_{label.index:05d}.png", label, config, est))
    if rrd:
        written.append(write_rrd(out / "ers.rrd", labels, estimates, config))
    return written


def _colors(values: np.ndarray) -> np.ndarray:
    from matplotlib import colormaps

    return (colormaps[CMAP](np.clip(values, 0, 1))[:, :3] * 255).astype(np.uint8)


def write_rrd(path: Path, labels: list[SceneLabel], estimates: dict, config: ErsConfig) -> Path:
    """A rerun recording: per scene (timeline ``scene``) the obstacles, the cup, the grid and the heat maps."""
    import os
    import tempfile

    import rerun as rr

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    rec = rr.RecordingStream("lerobot_lang_ers")
    rec.save(tmp)
    points = grid_points(config.grid_n, config.grid_half)
    step = 2 * config.grid_half / max(1, config.grid_n - 1)
    tiles = np.column_stack([points, np.zeros(len(points))])
    half_tile = np.tile([step / 2, step / 2, 0.001], (len(points), 1))
    for label in labels:
        rec.set_time("scene", sequence=label.index)
        obstacles = label.scene.obstacles
        rec.log("world/obstacles", rr.Boxes3D(
            centers=[[o.x, o.y, o.sz / 2] for o in obstacles], half_sizes=[[o.sx / 2, o.sy / 2, o.sz / 2] for o in obstacles],
            rotation_axis_angles=[rr.RotationAxisAngle(axis=[0, 0, 1], radians=o.yaw) for o in obstacles],
            colors=[[140, 90, 64]] * len(obstacles), fill_mode="solid"))
        rec.log("world/cup", rr.Cylinders3D(lengths=[CUP_HEIGHT], radii=[CUP_RADIUS], centers=[[0, 0, CUP_HEIGHT / 2]],
                                            colors=[[230, 25, 25]], fill_mode="solid"))
        rec.log("world/grid", rr.Points3D(tiles + [0, 0, 0.01], radii=0.008, colors=_colors(label.ers),
                                          labels=[f"ERS {v:.2f}" for v in label.ers], show_labels=False))
        rec.log("world/heatmap/actual", rr.Boxes3D(centers=tiles - [0, 0, 0.002], half_sizes=half_tile,
                                                   colors=_colors(label.ers), fill_mode="solid"))
        est = estimates.get(label.index)
        if est is not None:
            rec.log("world/heatmap/estimated", rr.Boxes3D(centers=tiles + [2 * config.grid_half + 0.4, 0, -0.002],
                                                          half_sizes=half_tile, colors=_colors(est), fill_mode="solid"))
    rec.flush()
    rec.disconnect()
    os.replace(tmp, path)
    return path
