"""``lerobot-lang push``: check a dataset, then publish it with lerobot's ``LeRobotDataset.push_to_hub``.

The dataset card (the hub's README.md) is lerobot's own (``create_lerobot_dataset_card``: its YAML
header, its info.json section), with a description of where the data comes from: the builder and
its protocols, the build command, language statistics (sentence templates, vocabulary size,
paraphrases per episode) and the check's verdict. ``push_to_hub`` takes the description as a
card argument and uploads the card from memory: nothing is written into the dataset folder.

``--dry-run`` lists the files ``push_to_hub`` would upload (the folder filtered with its ignore
patterns, by huggingface_hub's own ``filter_repo_objects``) and prints the card; it uploads nothing.
The token is huggingface_hub's (``HF_TOKEN``, or the file ``hf auth login`` writes) and is never
printed. An unreachable hub is a one-line error (exit 1).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path

from lerobot_lang import sidecar
from lerobot_lang.check import CheckReport

# LeRobotDataset.push_to_hub (lerobot 0.6.1) passes ignore_patterns=["images/"] (plus "videos/"
# with push_videos=False, which we do not use) to HfApi.upload_folder, which adds its defaults.
PUSH_IGNORE_PATTERNS = ["images/"]
CARD_TAGS = ["lerobot-lang", "language-conditioned"]
SOURCES = {
    "sim": "scripted-expert demonstrations in the MuJoCo tabletop (`lang_tabletop`, lerobot-lang)",
    "languagepolicies": "demonstrations of LanguagePolicies (Stepputtis et al., NeurIPS 2020), converted by lerobot-lang",
}


@dataclass
class LanguageStats:
    """Statistics of a dataset's sentences (the task, its task_aug paraphrases, subtasks, interjections)."""

    episodes: int
    tasks: int  # distinct canonical task sentences
    sentences: int  # distinct sentences of any kind
    templates: int  # distinct templates of the commands (task_aug rows), content words replaced by their category
    vocabulary: int  # distinct words
    paraphrases_min: int
    paraphrases_mean: float
    paraphrases_max: int
    interjections: int

    def markdown(self) -> str:
        return "\n".join([
            f"- episodes: {self.episodes}; distinct task sentences: {self.tasks}; distinct sentences: {self.sentences}",
            f"- command templates (task and paraphrases, content words replaced by their category): {self.templates}",
            f"- vocabulary size: {self.vocabulary} words",
            f"- paraphrases per episode (`task_aug` rows besides the task): min {self.paraphrases_min}, "
            f"mean {self.paraphrases_mean:.1f}, max {self.paraphrases_max}",
            f"- interjections (counter-orders mid-episode): {self.interjections}",
        ])


# ---------------------------------------------------------------- public API


def language_stats(root: Path) -> LanguageStats:
    """Count the sentences of the dataset at ``root`` from its language rows (first frame of each episode)."""
    from lerobot_lang.language.parser import tokenize

    episodes = _episode_language_rows(Path(root))
    tasks, commands, sentences, paraphrases, interjections = set(), set(), set(), [], 0
    for persistent, events in episodes.values():
        task_aug = [r["content"] for r in persistent if r.get("style") == "task_aug" and r.get("content")]
        # lerobot-annotate's convention, which our writer follows: the first task_aug row is the task itself
        tasks.update(task_aug[:1])
        commands.update(task_aug)
        paraphrases.append(max(len(task_aug) - 1, 0))
        texts = [r["content"] for r in (*persistent, *events) if r.get("content") and r.get("style") != "plan"]
        sentences.update(texts)
        interjections += sum(r.get("style") == "interjection" for r in events)
    words = Counter(word for sentence in sentences for word in tokenize(sentence))
    counts = paraphrases or [0]
    return LanguageStats(
        episodes=len(episodes),
        tasks=len(tasks),
        sentences=len(sentences),
        templates=len({_template(s) for s in commands}),
        vocabulary=len(words),
        paraphrases_min=min(counts),
        paraphrases_mean=sum(counts) / len(counts),
        paraphrases_max=max(counts),
        interjections=interjections,
    )


def upload_files(root: Path) -> list[str]:
    """The paths (relative to ``root``) that ``push_to_hub`` would upload, in upload_folder's order."""
    from huggingface_hub.utils import filter_repo_objects
    from huggingface_hub.utils._paths import DEFAULT_IGNORE_PATTERNS

    root = Path(root).resolve()
    files = [p.relative_to(root).as_posix() for p in sorted(root.glob("**/*")) if p.is_file()]
    return list(filter_repo_objects(files, ignore_patterns=PUSH_IGNORE_PATTERNS + DEFAULT_IGNORE_PATTERNS))


def card_kwargs(root: Path, repo_id: str, report: CheckReport) -> dict:
    """The arguments ``push_to_hub`` passes on to ``create_lerobot_dataset_card``."""
    return {"tags": CARD_TAGS + _build_tags(root), "license": "apache-2.0",
            "dataset_description": describe_dataset(root, repo_id, report)}


def dataset_card(root: Path, repo_id: str, report: CheckReport) -> str:
    """The README.md that ``push_to_hub`` would write on the hub for this dataset."""
    from lerobot.datasets.io_utils import load_info
    from lerobot.datasets.utils import create_lerobot_dataset_card

    kwargs = card_kwargs(root, repo_id, report)
    card = create_lerobot_dataset_card(dataset_info=load_info(Path(root)), repo_id=repo_id, **kwargs)
    return str(card)


def describe_dataset(root: Path, repo_id: str, report: CheckReport) -> str:
    """The card's description: sources, protocols, build command, language statistics, check verdict."""
    from lerobot.datasets.dataset_metadata import CODEBASE_VERSION

    build = _build_info(Path(root))
    source = SOURCES.get(build.get("builder"), build.get("builder") or f"unknown (no {sidecar.BUILD_FILE})")
    protocols = ", ".join(build.get("protocols") or []) or "none"
    versions = ", ".join(f"{k} {v}" for k, v in sorted((build.get("versions") or {}).items())) or "unknown"
    command = build.get("command", "unknown")
    return f"""A language-conditioned manipulation dataset built by lerobot-lang (a LeRobot plugin): every
frame carries lerobot's language
columns (`language_persistent`: the task and its paraphrases as `task_aug` rows, subtasks and plans;
`language_events`: interjections with their `say` speech atoms).

- **Source:** {source}
- **Task:** {build.get("task", "see meta/tasks.parquet")}; robot `{build.get("robot_type", "unknown")}`, {build.get("fps", "?")} fps
- **Protocols:** {protocols}
- **Expert noise (DART):** {f"{build['expert_noise']:g} rad per arm joint (executed; the labels are the expert's clean corrections)" if build.get("expert_noise") else "none"}
- **Build command:** `{command}`
- **Versions:** {versions}
- **Checked:** `lerobot-lang check` passed ({report.episodes} episodes, {report.frames} frames; checks: {", ".join(report.checks_run)})

### Language

{language_stats(root).markdown()}

### Use

```python
from lerobot.datasets.lerobot_dataset import LeRobotDataset
dataset = LeRobotDataset("{repo_id}", revision="{CODEBASE_VERSION}", video_backend="pyav")
```
"""


def push_dataset(root: Path, repo_id: str, report: CheckReport, *, private: bool, revision: str | None) -> None:
    """Upload with lerobot's own ``LeRobotDataset.push_to_hub`` (and its card, tags and version tag)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    # revision: push_to_hub branches --revision off dataset.revision, lerobot's default of which is the
    # "v3.0" tag that a new repo does not have yet; "main" always exists after create_repo.
    dataset = LeRobotDataset(repo_id, root=root, revision="main", video_backend="pyav")
    dataset.push_to_hub(branch=revision, private=private or None, **card_kwargs(root, repo_id, report))


def _episode_language_rows(root: Path) -> dict[int, tuple[list[dict], list[dict]]]:
    """Episode -> (persistent rows of its first frame, all its event rows), from the data parquet."""
    import numpy as np
    import pyarrow.compute as pc
    import pyarrow.parquet as pq

    out: dict[int, tuple[list[dict], list[dict]]] = {}
    for path in sorted((root / "data").glob("*/*.parquet")):
        columns = [c for c in ("episode_index", "language_persistent", "language_events")
                   if c in pq.read_schema(path).names]
        table = pq.read_table(path, columns=columns)
        episodes = table.column("episode_index").to_numpy()
        values, first = np.unique(episodes, return_index=True)
        persistent = table.column("language_persistent").take(first).to_pylist() if "language_persistent" in columns \
            else [[] for _ in first]
        events = {int(e): [] for e in values}
        if "language_events" in columns:
            column = table.column("language_events")
            rows = np.flatnonzero(pc.fill_null(pc.list_value_length(column), 0).to_numpy() > 0)
            for row, frame_events in zip(rows, column.take(rows).to_pylist(), strict=True):
                events[int(episodes[row])] += frame_events
        for episode, rows in zip(values, persistent, strict=True):
            out[int(episode)] = (rows or [], events[int(episode)])
    return out


def _template(sentence: str) -> str:
    """``sentence`` with its content words (verbs, colours, sizes, shapes, nouns, amounts) as ``{category}``."""
    from lerobot_lang.language.parser import (
        _segment,  # the parser's own segmentation into known phrases
    )

    items, unknown = _segment(sentence)
    return " ".join(base if category == "filler" else f"{{{category}}}" for category, base in items) + (
        " {unknown}" * bool(unknown))


def _build_info(root: Path) -> dict:
    try:
        return sidecar.read_build(root)
    except sidecar.SidecarError:
        return {}  # the card says "unknown"; the check reports the dataset itself


def _build_tags(root: Path) -> list[str]:
    build = _build_info(Path(root))
    return [str(build[k]) for k in ("builder", "task") if build.get(k)]
