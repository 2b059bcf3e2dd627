"""Whole episodes for training LanguagePolicies under an unmodified ``lerobot-train``.

LP trains on whole trajectories from their first step, padded to T (seed-systems-facts §1.6),
while lerobot's sampler hands the policy single frames. The policy therefore reads the dataset
once (:meth:`EpisodeCache.from_dataset`: the data parquet files under ``dataset_meta.root`` and the
episode entries of its sidecar, read by :mod:`lerobot_lang.sidecar`) and :meth:`EpisodeCache.draw`
turns each sampled frame's ``episode_index`` into its whole episode. lerobot samples frames
uniformly, so an episode is drawn in proportion to its length. FCVN and rvlnbert keep only each
episode's first frame (:func:`first_frame_cache`) for LP's per-episode targets; rvlnbert asks for the
target in force at each sample's frame (:meth:`EpisodeCache.target_slots_at`: after a counter-order,
the interjection's).

Per episode, following LP's preprocessing (§1.6): the targets are the dataset's ``action`` rows
(the commanded next joint state: what LP's rolled-by-one state is for), min-max normalised with
the processor's numbers; an episode longer than T is linearly resampled to T steps, a shorter one
edge-padded; the phase target is ``linspace(0, 1, length)`` edge-padded. The sentence of frame t
is the task until the first interjection, then each interjection's text from its frame on; the
attention target of frame t is the detection slot(s) whose class id is the target's
(``spec["target"]``, and ``spec["final"]["target"]`` after an interjection). For pick_pour that is
the cup for the whole episode (LP has no combined task: it trains pick and pour separately).

With ``split_subtasks`` the cache holds LP's own unit instead: each ``subtask`` row of an episode
(for pick_pour: the pick, then the pour) is a trajectory of its own, from its first frame, with the
sub-task's sentence, its target (the cup for the pick, the bowl for the pour; found by parsing the
sentence against the scene) and freshly generated paraphrases of it (seeded per episode). A sampled
frame then stands for the sub-task it lies in, found from the batch's global ``index`` (lerobot's
preprocessor keeps ``index`` and ``episode_index`` but drops ``frame_index``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import torch
from lerobot.utils.constants import ACTION, OBS_STATE
from torch import Tensor

from lerobot_lang.language import ObjectSpec, parse_command
from lerobot_lang.language.catalog import catalog_problem
from lerobot_lang.language.sentences import generate_paraphrases, make_spec
from lerobot_lang.sidecar import (
    EPISODE_UID_FEATURE,
    EPISODES_FILE,
    episodes_path,
    read_build,
    read_episode_entries_or_none,
)

from .constants import OBJECT_ROW_DIM, OBS_OBJECTS, objects_shape_problem
from .processor_minmax import lp_minmax_stats

COLUMNS = (OBS_STATE, ACTION, OBS_OBJECTS, "episode_index", "frame_index", "index")
REPAIR_HINT = "run `lerobot-lang repair --root DS --from SOURCE_DS` to renumber the task specs"


@dataclass
class EpisodeDraw:
    """Whole episodes for one batch: (B, T, ...) tensors plus the sentences they index."""

    start: Tensor  # (B, D) normalised first state
    targets: Tensor  # (B, T, D) normalised next states
    objects: Tensor  # (B, T, N, 5) detection rows of each frame
    target_slots: Tensor  # (B, T, N) 1 where a row's class is the frame's target class
    mask: Tensor  # (B, T) 1 for t < length
    phase: Tensor  # (B, T) LP's phase target
    length: Tensor  # (B,) steps after resampling (<= T)
    sentence_ids: Tensor  # (B, T) index into ``sentences`` of each frame's command
    sentences: list[str]  # the batch's distinct sentences

    def to(self, device: torch.device | str) -> EpisodeDraw:
        moved = {f.name: getattr(self, f.name) for f in fields(self)}
        return EpisodeDraw(**{k: v.to(device) if isinstance(v, Tensor) else v for k, v in moved.items()})


@dataclass
class _Episode:
    start: np.ndarray  # (D,) raw
    targets: np.ndarray  # (T, D) raw, resampled / padded
    objects: np.ndarray  # (T, N, 5)
    target_class: np.ndarray  # (T,) int
    length: int
    segments: list[tuple[int, str]]  # (first frame, sentence), first frame 0 first
    class_changes: list[tuple[int, int]]  # (raw first frame, target class id): the task's, then each interjection's
    paraphrases: list[str]


class EpisodeCache:
    """Every episode of a dataset, normalised and padded to T, indexed by ``episode_index``."""

    def __init__(self, episodes: dict[tuple[int, int], _Episode], low: np.ndarray, high: np.ndarray, max_length: int,
                 first_index: dict[int, int] | None = None,
                 action_range: tuple[np.ndarray, np.ndarray] | None = None):
        """``episodes`` is keyed by (episode_index, first frame): one key per episode, or per sub-task;
        ``first_index`` is each episode's global ``index`` at frame 0; ``low`` / ``high`` normalise the
        states, ``action_range`` the targets (default: the states' range, LP's shared one)."""
        action_low, action_high = (low, high) if action_range is None else action_range
        self.max_length = max_length
        self.first_index = first_index or {}
        self.rows: dict[int, list[tuple[int, int]]] = {}  # episode_index -> [(first frame, cache row)]
        for row, (index, first) in enumerate(episodes):
            self.rows.setdefault(index, []).append((first, row))
        eps = list(episodes.values())
        self.start = _normalise(torch.from_numpy(np.stack([e.start for e in eps])), low, high)
        self.targets = _normalise(torch.from_numpy(np.stack([e.targets for e in eps])), action_low, action_high)
        self.objects = torch.from_numpy(np.stack([e.objects for e in eps]))
        self.target_class = torch.from_numpy(np.stack([e.target_class for e in eps]))
        self.length = torch.tensor([e.length for e in eps])
        self.segments = [e.segments for e in eps]
        self.class_changes = [e.class_changes for e in eps]
        self.paraphrases = [e.paraphrases for e in eps]

    @classmethod
    def from_dataset(cls, root: Path, stats: dict, max_length: int, split_subtasks: bool = False) -> EpisodeCache:
        """Read ``root``'s data parquet files and sidecar; ``stats`` are the processor's (LP min-max)."""
        root = Path(root)
        frames = _read_frames(root)
        entries = _read_sidecar(root)
        episodes, first_index = {}, {}
        for index, rows in _episode_rows(frames["episode_index"], frames["frame_index"]).items():
            first_index[index] = int(frames["index"][rows[0]])
            if index not in entries:
                raise ValueError(f"episode {index} of {root} has no entry in {EPISODES_FILE}: {REPAIR_HINT}")
            _check_uid(root, index, frames, rows, entries[index])
            episode = {k: v[rows] for k, v in frames.items() if k != EPISODE_UID_FEATURE}
            if split_subtasks and entries[index].get("subtasks"):
                for sub in entries[index]["subtasks"]:
                    part = {k: v[sub["start"]:sub["end"]] for k, v in episode.items()}
                    episodes[index, sub["start"]] = _make_subtask_episode(part, entries[index], sub, max_length)
            else:
                episodes[index, 0] = _make_episode(episode, entries[index], max_length)
        low, high = (np.asarray(stats[OBS_STATE][k], dtype=np.float32) for k in ("min", "max"))
        action_range = tuple(np.asarray(stats[ACTION][k], dtype=np.float32) for k in ("min", "max"))
        return cls(episodes, low, high, max_length, first_index, action_range)

    def draw(self, episode_index: Tensor, paraphrase_prob: float, index: Tensor | None = None) -> EpisodeDraw:
        """The whole episodes (or the sub-tasks holding the frames of global ``index``) of
        ``episode_index`` (B,); each task becomes one of its paraphrases with probability
        ``paraphrase_prob`` (torch's global RNG)."""
        episodes = [int(i) for i in episode_index.reshape(-1).tolist()]
        frames = [0] * len(episodes) if index is None else [
            int(g) - self.first_index.get(e, 0) for e, g in zip(episodes, index.reshape(-1).tolist(), strict=True)]
        rows = torch.tensor([self._row(e, f) for e, f in zip(episodes, frames, strict=True)])
        return self.draw_rows(rows, paraphrase_prob)

    def draw_uniform(self, n: int, paraphrase_prob: float) -> EpisodeDraw:
        """``n`` trajectories drawn uniformly from the whole cache (torch's global RNG): LP's own sampling,
        every episode (or sub-task) equally often, whatever its length."""
        return self.draw_rows(torch.randint(len(self.length), (n,)), paraphrase_prob)

    def draw_rows(self, rows: Tensor, paraphrase_prob: float) -> EpisodeDraw:
        """The cache rows ``rows`` (B,) as a batch."""
        steps = torch.arange(self.max_length)
        length = self.length[rows]
        target_class = self.target_class[rows]
        objects = self.objects[rows]
        sentence_ids, sentences = self._sentences(rows.tolist(), paraphrase_prob)
        return EpisodeDraw(
            start=self.start[rows],
            targets=self.targets[rows],
            objects=objects,
            target_slots=((objects[..., 0] == target_class[..., None]) & (target_class[..., None] > 0)).float(),
            mask=(steps < length[:, None]).float(),
            phase=(steps / (length[:, None] - 1).clamp(min=1)).clamp(max=1.0),
            length=length,
            sentence_ids=sentence_ids,
            sentences=sentences,
        )

    def target_slots_at(self, episode_index: Tensor, index: Tensor) -> Tensor:
        """(B, N) 1 on the detection rows of the target in force at each sample's frame (global ``index``):
        the task's target, and from an interjection's frame on the interjection's. Rows are per object,
        so the episode's first-frame rows stand for every frame."""
        episodes = [int(i) for i in episode_index.reshape(-1).tolist()]
        frames = [int(g) - self.first_index.get(e, 0) for e, g in zip(episodes, index.reshape(-1).tolist(), strict=True)]
        rows = [self._row(e, f) for e, f in zip(episodes, frames, strict=True)]
        classes = torch.tensor([next(c for first, c in reversed(self.class_changes[row]) if first <= frame)
                                for row, frame in zip(rows, frames, strict=True)])
        objects = self.objects[rows, 0]
        return ((objects[..., 0] == classes[:, None]) & (classes[:, None] > 0)).float()

    def _row(self, episode_index: int, frame: int = 0) -> int:
        """The cache row of the episode (or of its sub-task that holds ``frame``)."""
        if episode_index not in self.rows:
            raise KeyError(f"episode {episode_index} is not in the policy's episode cache "
                           f"({len(self.rows)} episodes, from {min(self.rows)})")
        parts = self.rows[episode_index]
        return next((row for first, row in reversed(parts) if first <= frame), parts[0][1])

    def _sentences(self, rows: list[int], paraphrase_prob: float) -> tuple[Tensor, list[str]]:
        """Each frame's index into the batch's distinct sentences (encoded once each), and those sentences."""
        ids = torch.zeros(len(rows), self.max_length, dtype=torch.long)
        index: dict[str, int] = {}
        for b, row in enumerate(rows):
            for k, (first, sentence) in enumerate(self.segments[row]):
                if k == 0:
                    sentence = self._maybe_paraphrase(row, sentence, paraphrase_prob)
                ids[b, first:] = index.setdefault(sentence, len(index))
        return ids, list(index)

    def _maybe_paraphrase(self, row: int, sentence: str, prob: float) -> str:
        options = self.paraphrases[row]
        if options and float(torch.rand(())) < prob:
            return options[int(torch.randint(len(options), ()))]
        return sentence


FIRST_FRAME_T = 2  # a first-frame cache keeps 2 steps per episode: only frame 0 is read


def episode_cache(dataset_meta, dataset_stats: dict | None, min_norm_range: float, max_length: int,
                  split_subtasks: bool = False, shared_range: bool = True) -> EpisodeCache | None:
    """The training dataset's episodes, normalised with the processor's numbers (``lp_minmax_stats`` of
    ``dataset_stats``, else of ``dataset_meta.stats``, with the config's ``shared_state_action_range``
    as ``shared_range``); None without ``dataset_meta`` (inference only)."""
    if dataset_meta is None:
        return None
    stats = lp_minmax_stats(dataset_stats or dataset_meta.stats, min_norm_range, shared=shared_range)
    return EpisodeCache.from_dataset(dataset_meta.root, stats, max_length, split_subtasks=split_subtasks)


def first_frame_cache(dataset_meta, dataset_stats: dict | None, min_norm_range: float,
                      shared_range: bool = True) -> EpisodeCache | None:
    """Each training episode's first frame (start state, detections, target row) for policies that need
    LP's per-episode targets but not whole trajectories (FCVN, rvlnbert); None without ``dataset_meta``."""
    return episode_cache(dataset_meta, dataset_stats, min_norm_range, FIRST_FRAME_T, shared_range=shared_range)


def _normalise(x: Tensor, low: np.ndarray, high: np.ndarray) -> Tensor:
    """lerobot's MIN_MAX, to [-1, 1] (the widened LP ranges are never empty)."""
    low_t, high_t = torch.from_numpy(low), torch.from_numpy(high)
    return 2 * (x.float() - low_t) / (high_t - low_t) - 1


def _read_frames(root: Path) -> dict[str, np.ndarray]:
    files = sorted((root / "data").glob("**/*.parquet"))
    if not files:
        raise FileNotFoundError(f"no data parquet files under {root / 'data'}")
    columns = [*COLUMNS, *([EPISODE_UID_FEATURE] if EPISODE_UID_FEATURE in pq.read_schema(files[0]).names else [])]
    table = pa.concat_tables(pq.read_table(f, columns=columns) for f in files)
    frames = {name: _numeric(table.column(name)) for name in columns}
    if problem := objects_shape_problem(frames[OBS_OBJECTS].shape[1:]):
        raise ValueError(problem)
    frames[OBS_OBJECTS] = frames[OBS_OBJECTS].reshape(len(frames[OBS_OBJECTS]), -1, OBJECT_ROW_DIM)  # (rows, N, 5)
    return frames


def _numeric(column: pa.ChunkedArray) -> np.ndarray:
    """A (nested) list column as one numpy array of shape (rows, *feature shape)."""
    parts = []
    for chunk in column.chunks:
        if len(chunk) == 0:
            continue
        shape = [len(chunk)]
        if isinstance(chunk, pa.ExtensionArray):
            chunk = chunk.storage
        while pa.types.is_list(chunk.type) or pa.types.is_fixed_size_list(chunk.type):
            width = chunk.type.list_size if pa.types.is_fixed_size_list(chunk.type) else None
            chunk = chunk.flatten()
            shape.append(width or len(chunk) // int(np.prod(shape)))
        parts.append(chunk.to_numpy(zero_copy_only=False).reshape(shape))
    return np.concatenate(parts)


def _read_sidecar(root: Path) -> dict[int, dict]:
    if problem := catalog_problem(read_build(root)):
        raise ValueError(f"{root}: {problem}")
    entries = read_episode_entries_or_none(root)
    if entries is None:
        raise FileNotFoundError(f"{episodes_path(root)} is missing: LanguagePolicies trains on datasets built by "
                                "`lerobot-lang build` (it needs each episode's target object and paraphrases); "
                                f"after lerobot-edit-dataset, {REPAIR_HINT}")
    return {int(e["episode_index"]): e for e in entries}


def _check_uid(root: Path, index: int, frames: dict[str, np.ndarray], rows: np.ndarray, entry: dict) -> None:
    """The episode's uid column (format version 2) must be its entry's: else the sidecar is stale."""
    if EPISODE_UID_FEATURE not in frames or "uid" not in entry:
        return
    if int(frames[EPISODE_UID_FEATURE][rows[0]].reshape(-1)[0]) != int(entry["uid"]):
        raise ValueError(f"episode {index} of {root} does not match its entry in {EPISODES_FILE} (the dataset was "
                         f"edited by lerobot's tools): {REPAIR_HINT}")


def _episode_rows(episode_index: np.ndarray, frame_index: np.ndarray) -> dict[int, np.ndarray]:
    order = np.lexsort((frame_index, episode_index))
    indices, starts = np.unique(episode_index[order], return_index=True)
    return {int(i): rows for i, rows in zip(indices, np.split(order, starts[1:]), strict=True)}


def _make_episode(frames: dict[str, np.ndarray], entry: dict, max_length: int) -> _Episode:
    steps = len(frames[ACTION])
    source = _source_frames(steps, max_length)
    length = min(steps, max_length)
    targets = _resample(frames[ACTION], source)
    segments = [(0, entry["task"])] + [(_step_of(i["frame"], steps, length), i["text"]) for i in entry["interjections"]]
    classes = [_class_id(entry["spec"]["target"])]
    classes += [_class_id(entry["spec"].get("final", entry["spec"])["target"])] * len(entry["interjections"])
    target_class = np.zeros(max_length, dtype=np.int64)
    for (first, _), class_id in zip(segments, classes, strict=True):
        target_class[first:] = class_id
    raw_firsts = [0, *(i["frame"] for i in entry["interjections"])]
    return _Episode(
        start=frames[OBS_STATE][0],
        targets=_pad(targets, max_length),
        objects=_pad(frames[OBS_OBJECTS][np.rint(source).astype(int)], max_length),
        target_class=target_class,
        length=length,
        segments=segments,
        class_changes=list(zip(raw_firsts, classes, strict=True)),
        paraphrases=list(entry.get("task_aug", [])),
    )


def _make_subtask_episode(frames: dict[str, np.ndarray], entry: dict, sub: dict, max_length: int) -> _Episode:
    """One sub-task of an episode as its own LP trajectory (see the module docstring)."""
    scene = [ObjectSpec(o["kind"], o["color"], o.get("size"), o.get("shape")) for o in entry["spec"]["scene"]]
    try:
        command = parse_command(sub["text"], scene)
    except ValueError as error:
        raise ValueError(f"episode {entry['episode_index']}: sub-task sentence {sub['text']!r} does not parse "
                         f"against its scene ({error})") from None
    rng = np.random.default_rng([int(entry["episode_index"]), int(sub["start"])])
    spec = make_spec(command.action, scene, rng, target_index=command.target_index, amount=command.amount)
    subtask_entry = {"task": sub["text"], "interjections": [], "spec": {"target": scene[command.target_index].to_dict()},
                     "task_aug": generate_paraphrases(spec, scene, rng, exclude=(sub["text"],))}
    return _make_episode(frames, subtask_entry, max_length)


def _source_frames(steps: int, max_length: int) -> np.ndarray:
    """Fractional source frame of each kept step: all frames, or T evenly spaced ones (LP resamples)."""
    if steps <= max_length:
        return np.arange(steps, dtype=np.float64)
    return np.linspace(0, steps - 1, max_length)


def _resample(values: np.ndarray, source: np.ndarray) -> np.ndarray:
    frames = np.arange(len(values))
    columns = [np.interp(source, frames, values[:, d]) for d in range(values.shape[1])]
    return np.stack(columns, axis=1).astype(np.float32)


def _pad(values: np.ndarray, max_length: int) -> np.ndarray:
    """Edge-pad along time to ``max_length`` (LP pads trajectories with their last row)."""
    pad = [(0, max_length - len(values))] + [(0, 0)] * (values.ndim - 1)
    return np.pad(values, pad, mode="edge")


def _step_of(frame: int, steps: int, length: int) -> int:
    return min(int(round(frame * (length - 1) / max(steps - 1, 1))), length - 1)


def _class_id(target: dict) -> int:
    return ObjectSpec(target["kind"], target["color"], target.get("size"), target.get("shape")).class_id
