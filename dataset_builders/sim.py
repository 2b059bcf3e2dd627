"""Scripted-expert demos of the lang_tabletop env as a LeRobot dataset (``lerobot-lang build sim``).

Only successful demos are kept. ``cameras`` picks the recorded cameras (``observation.images.<cam>``
videos); with none the dataset has no image feature at all and nothing is rendered but the rare
segmentation pass of the detections (``observation.objects``, computed on the ``camera_size`` pixel grid
either way, so they equal a camera build's). Episode ``i`` draws expert seeds ``expert_seed(seed, i, 0)``,
``expert_seed(seed, i, 1)``, ... until the expert succeeds, so an episode depends only on
``(seed, i)``: the dataset is the same for any ``workers`` or ``shards``. Each shard of ``n`` episodes may spend
``ATTEMPTS_PER_EPISODE * n`` expert rollouts before the build gives up. Each episode's expert seed
and attempt count are kept in its ``info`` (its task-spec entry in the sidecar).
"""

from __future__ import annotations

import functools
import itertools
import shlex
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dataset_builders import IMAGE_STORAGES
from dataset_builders.scaleout import IN_PROCESS, ScaleOut, SlurmSubmission, scale_argv
from lerobot_lang.envs.episode import EpisodeRecord
from lerobot_lang.errors import Failure, InputError
from lerobot_lang.language.catalog import CATALOG_VERSION
from lerobot_lang.tasks import CONTROL_HZ, TASKS, Protocol

ATTEMPTS_PER_EPISODE = 5
CAMERA_SIDE_RANGE = (16, 1024)
CAMERAS = ("top", "front")  # the env's cameras
MAX_EXPERT_NOISE = 0.2  # rad: DART noise beyond this makes the scripted expert fail most picks
EpisodeSource = Callable[..., EpisodeRecord]
"""``source(task, seed, camera_size=(h, w), protocol=Protocol, cameras=("top",)) -> EpisodeRecord``, like
``collect_episode``."""


class BuildInputError(InputError):
    """A builder argument is invalid; nothing has been written."""


class ExpertGaveUp(Failure):
    """The expert failed too often to produce the requested number of demos."""


@dataclass(frozen=True)
class BuildReport:
    """What a sim build produced."""

    out: Path
    task: str
    episodes: int
    frames: int
    attempts: int
    seconds: float

    @property
    def success_rate(self) -> float:
        """Successful expert demos per expert rollout."""
        return self.episodes / self.attempts

    def summary(self) -> str:
        return (
            f"wrote {self.episodes} {self.task!r} episodes ({self.frames} frames) to {self.out} in "
            f"{self.seconds:.1f}s; expert success rate {self.success_rate:.0%} ({self.episodes}/{self.attempts})"
        )


BENIGN = Protocol()  # the default protocol (frozen): no clutter, disturbance, interjection ...


def build_sim(
    task: str,
    episodes: int,
    seed: int,
    out: Path,
    scale: ScaleOut = IN_PROCESS,
    camera_size: tuple[int, int] = (128, 128),
    protocol: Protocol = BENIGN,
    overwrite: bool = False,
    episode_source: EpisodeSource | None = None,
    repo_id: str | None = None,
    cameras: Sequence[str] = ("top",),
    image_storage: str = "video",
    expert_noise: float = 0.0,
) -> BuildReport:
    """Write ``episodes`` successful expert demos of ``task`` to the LeRobot dataset ``out``.

    ``cameras``: the recorded cameras, in order (``()``: none, no image feature); ``image_storage``
    (:data:`dataset_builders.IMAGE_STORAGES`): their frames as videos or as lerobot's PNG images.
    ``expert_noise`` (rad, 0..``MAX_EXPERT_NOISE``): DART demos, the env executes the expert's actions
    with that much Gaussian noise on each arm joint and the labels stay the expert's clean actions
    (:func:`lerobot_lang.envs.rollout.collect_episode`). ``episode_source`` defaults to the scripted expert ``lerobot_lang.envs.rollout.collect_episode``;
    with more than one shard (``scale``: :class:`dataset_builders.scaleout.ScaleOut`) it must be picklable.
    Returns the report, or a :class:`dataset_builders.scaleout.SlurmSubmission` for a slurm build. Raises :class:`BuildInputError` or
    :class:`FileExistsError` before anything is written, :class:`ExpertGaveUp` if demos run short.
    """
    _check_sim_args(task, episodes, seed, camera_size, protocol, cameras, image_storage, expert_noise)
    cameras = tuple(cameras)
    from dataset_builders.shards import write_sharded  # imports torch: slow
    from lerobot_lang.publish import check_output_dir
    from lerobot_lang.sidecar import read_episode_entries

    out = check_output_dir(out, overwrite)
    started = time.monotonic()
    make_records = functools.partial(
        successful_demos, task=task, seed=seed, camera_size=tuple(camera_size), protocol=protocol, source=episode_source,
        cameras=cameras, expert_noise=float(expert_noise),
    )
    written = write_sharded(
        make_records,
        episodes,
        out,
        scale=scale,
        repo_id=repo_id or f"local/{out.name}",
        fps=CONTROL_HZ,
        build_command=sim_command(task, episodes, seed, out, scale, camera_size, protocol, cameras, image_storage,
                                  expert_noise),
        overwrite=overwrite,
        image_storage=image_storage,
        build_info={
            "builder": "sim",
            "catalog_version": CATALOG_VERSION,
            "task": task,
            "seed": seed,
            "workers": scale.workers,
            "camera_size": list(camera_size),
            "cameras": list(cameras),
            "image_storage": image_storage,
            "expert_noise": float(expert_noise),
            "protocol": protocol.to_dict(),
            "protocols": protocol.names,
        },
    )
    if isinstance(written, SlurmSubmission):
        return written
    entries = read_episode_entries(out)
    return BuildReport(
        out=out,
        task=task,
        episodes=len(entries),
        frames=sum(entry["length"] for entry in entries),
        attempts=sum(entry["info"]["expert_attempts"] for entry in entries),
        seconds=time.monotonic() - started,
    )


def expert_seed(seed: int, episode_index: int, attempt: int) -> int:
    """The expert seed of one attempt at one episode: a 32-bit hash of the three numbers."""
    return int(np.random.SeedSequence([seed, episode_index, attempt]).generate_state(1)[0])


def successful_demos(
    indices: Sequence[int],
    *,
    task: str,
    seed: int,
    camera_size: tuple[int, int],
    protocol: Protocol,
    source: EpisodeSource | None = None,
    cameras: tuple[str, ...] = ("top",),
    expert_noise: float = 0.0,
) -> Iterator[EpisodeRecord]:
    """Yield one successful expert demo per episode index, re-drawing failed ones."""
    source = source or _scripted_expert()
    noise = {"expert_noise": expert_noise} if expert_noise > 0 else {}  # DART; a clean source needs no such argument
    budget = ATTEMPTS_PER_EPISODE * len(indices)
    attempts = 0
    for index in indices:
        for attempt in itertools.count():
            if attempts == budget:
                raise ExpertGaveUp(
                    f"the {task!r} expert failed too often: {budget} rollouts gave only {index - indices[0]} "
                    f"successful demos for episodes {indices[0]}..{indices[-1]} "
                    f"(seed {seed}, protocols {protocol.names})"
                )
            attempts += 1
            episode_seed = expert_seed(seed, index, attempt)
            record = source(task, episode_seed, camera_size=camera_size, protocol=protocol, cameras=cameras, **noise)
            if record.success:
                record.info = {**record.info, "expert_seed": episode_seed, "expert_attempts": attempt + 1}
                yield record
                break


def sim_command(
    task: str,
    episodes: int,
    seed: int,
    out: Path,
    scale: ScaleOut,
    camera_size: tuple[int, int],
    protocol: Protocol,
    cameras: Sequence[str] = ("top",),
    image_storage: str = "video",
    expert_noise: float = 0.0,
) -> str:
    """The ``lerobot-lang build sim`` command line that makes this build."""
    argv = ["lerobot-lang", "build", "sim", "--task", task, "--episodes", str(episodes), "--seed", str(seed)]
    argv += ["--out", str(out), *scale_argv(scale), "--camera-size", "{}x{}".format(*camera_size)]
    argv += ["--cameras", ",".join(cameras) or "none"]
    if image_storage != "video":
        argv += ["--image-storage", image_storage]
    if expert_noise > 0:
        argv += ["--expert-noise", f"{expert_noise:g}"]
    for name in protocol.names:
        argv += ["--protocol", name]
    return shlex.join(argv)


def _scripted_expert() -> EpisodeSource:
    from lerobot_lang.envs.rollout import (
        collect_episode,  # lerobot_lang/__init__ defaulted MUJOCO_GL=egl
    )

    return collect_episode


def _check_sim_args(
    task: str, episodes: int, seed: int, camera_size: Sequence[int], protocol: Protocol,
    cameras: Sequence[str], image_storage: str, expert_noise: float,
) -> None:
    if task not in TASKS:
        raise BuildInputError(f"unknown task {task!r}; choose one of {', '.join(TASKS)}")
    for name, value, low in (("episodes", episodes, 1), ("seed", seed, 0)):
        if not _is_int(value) or value < low:
            raise BuildInputError(f"{name} must be an integer >= {low}, got {value!r}")
    low, high = CAMERA_SIDE_RANGE
    sides_ok = isinstance(camera_size, Sequence) and len(camera_size) == 2
    if not sides_ok or not all(_is_int(n) and low <= n <= high and n % 2 == 0 for n in camera_size):
        raise BuildInputError(f"camera_size must be (height, width), even integers in {low}..{high}: {camera_size!r}")
    if not isinstance(protocol, Protocol):
        raise BuildInputError(f"protocol must be a Protocol, got {type(protocol).__name__}")
    if isinstance(cameras, str) or any(c not in CAMERAS for c in cameras) or len(set(cameras)) != len(cameras):
        raise BuildInputError(f"cameras must be distinct names from {', '.join(CAMERAS)} (() for none), got {cameras!r}")
    if image_storage not in IMAGE_STORAGES:
        raise BuildInputError(f"image_storage must be one of {', '.join(IMAGE_STORAGES)}, got {image_storage!r}")
    if isinstance(expert_noise, bool) or not isinstance(expert_noise, int | float) or not 0 <= expert_noise <= MAX_EXPERT_NOISE:
        raise BuildInputError(f"expert_noise must be a number of radians in 0..{MAX_EXPERT_NOISE}, got {expert_noise!r}")


def _is_int(value) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)
