"""``task_spec``: for our builders' datasets (the sidecar's ``episodes.jsonl``), the sentence, its
paraphrases (the ``task_aug`` rows) and the interjections parse (``lerobot_lang.language.parser.parse_command``)
to the recorded task spec; skipped with a note for other datasets.

A recorded human sentence that its builder already flagged (the entry's ``info["warnings"]``, e.g. an
LP ``voice`` our parser reads differently) is a warning, not an error.

First, the sidecar must belong to these episodes: each episode's ``episode_uid`` (the data column our
writer adds, :data:`lerobot_lang.sidecar.EPISODE_UID_FEATURE`) must be the uid of its entry. lerobot's
edit tools (``lerobot-edit-dataset`` delete_episodes, split, merge, remove_feature) keep that column
with the frames but neither copy nor renumber the sidecar, so their outputs fail here (no sidecar, or
a stale one) until ``lerobot-lang repair --root DS --from SOURCE`` rebuilt it.
"""

from __future__ import annotations

from lerobot_lang import sidecar
from lerobot_lang.check.data import DataFile, Dataset, episode_slices, is_list, storage
from lerobot_lang.check.report import ERROR, NOTE, WARNING, Collector

EPISODES_FILE = str(sidecar.EPISODES_FILE)  # the file the findings name


def repair_hint(root) -> str:
    return f"run `lerobot-lang repair --root {root} --from <the dataset(s) it was made from>`"


def check(ds: Dataset, out: Collector) -> None:
    """Our builders' sidecar: it matches the episodes (uids); each sentence, paraphrase and interjection
    parses to the recorded spec."""
    uids = _episode_uids(ds, out)
    if not sidecar.has_episode_entries(ds.root):
        if uids:
            out.add("task_spec", ERROR, EPISODES_FILE, "", f"missing, but the frames carry lerobot-lang's "
                    f"{sidecar.EPISODE_UID_FEATURE} column: a copy made by a tool that does not carry the sidecar "
                    f"(lerobot-edit-dataset)? {repair_hint(ds.root)}")
        else:
            out.add("task_spec", NOTE, EPISODES_FILE, "", "no sidecar (not built by lerobot-lang): check skipped")
        return
    entries, bad_lines = [], False
    for _, entry, error in sidecar.iter_episode_lines(ds.root):
        if error is not None:
            out.add("task_spec", ERROR, EPISODES_FILE, "", error, kind="line")
            bad_lines = True
        else:
            entries.append(entry)
    if bad_lines or (uids and not _entries_match_uids(ds, entries, uids, out)):
        return
    meta = ds.meta
    lengths = dict(zip(meta["episode_index"], meta["length"], strict=True))
    tasks = dict(zip(meta["episode_index"], meta.get("tasks", [None] * len(lengths)), strict=True))
    task_aug = _task_aug_rows(ds.files)
    if len(entries) != len(lengths):
        out.add("task_spec", ERROR, EPISODES_FILE, "", f"{len(entries)} entries for {len(lengths)} episodes")
    for entry in entries:
        episode = entry.get("episode_index")
        if episode not in lengths:
            out.add("task_spec", ERROR, EPISODES_FILE, "episode_index", f"{episode} is not an episode of the "
                    "dataset", episode=episode)
            continue
        if entry.get("length") != lengths[episode]:
            out.add("task_spec", ERROR, EPISODES_FILE, "length", f"says {entry.get('length')}, meta/episodes "
                    f"says {lengths[episode]}", episode=episode)
        if tasks[episode] is not None and entry.get("task") not in tasks[episode]:
            out.add("task_spec", ERROR, EPISODES_FILE, "task", f"{entry.get('task')!r} is not the episode's "
                    f"task in meta/episodes {tasks[episode]}", episode=episode)
        _check_entry_sentences(entry, task_aug.get(episode), out)


def _episode_uids(ds: Dataset, out: Collector) -> dict[int, int]:
    """Each episode's ``episode_uid`` ({} without the column); an episode whose frames disagree is an error."""
    uids = {}
    for data in ds.files:
        if sidecar.EPISODE_UID_FEATURE not in data.table.column_names:
            continue
        column = storage(data.table.column(sidecar.EPISODE_UID_FEATURE).combine_chunks())
        while is_list(column.type):
            column = column.flatten()
        values = column.to_numpy(zero_copy_only=False)
        if len(values) != len(data.episode_index):
            continue  # a shape problem, reported by the schema check
        for episode, start, end in episode_slices(data):
            if (values[start:end] != values[start]).any():
                out.add("task_spec", ERROR, data.relpath, sidecar.EPISODE_UID_FEATURE, "changes within the "
                        "episode (every frame of an episode carries its episode's uid)", episode=episode)
            uids[episode] = int(values[start])
    return uids


def _entries_match_uids(ds: Dataset, entries: list[dict], uids: dict[int, int], out: Collector) -> bool:
    """Whether the entry of each episode (by ``episode_index``) has the episode's uid; errors if not."""
    by_index = {entry.get("episode_index"): entry for entry in entries}
    stale = [(episode, uid, (by_index.get(episode) or {}).get("uid")) for episode, uid in sorted(uids.items())
             if (by_index.get(episode) or {}).get("uid") != uid]
    extra = sorted(set(by_index) - set(uids), key=str)
    for episode, uid, recorded in stale:
        recorded_text = "no entry" if episode not in by_index else f"its entry has uid {recorded}"
        out.add("task_spec", ERROR, EPISODES_FILE, "uid", f"the episode's {sidecar.EPISODE_UID_FEATURE} is {uid}, "
                f"{recorded_text}: the sidecar does not describe these episodes (lerobot-edit-dataset renumbers "
                f"episodes but not the sidecar); {repair_hint(ds.root)}", episode=episode, kind="uid")
    if extra and not stale:
        out.add("task_spec", ERROR, EPISODES_FILE, "episode_index", f"entries for episodes the dataset does not "
                f"have: {extra[:10]}; {repair_hint(ds.root)}")
    return not stale and not extra


def _task_aug_rows(files: list[DataFile]) -> dict[int, list[str]]:
    """Each episode's ``task_aug`` row contents (from its first frame's persistent rows)."""
    out = {}
    for data in files:
        if "language_persistent" not in data.table.column_names:
            continue
        for episode, start, _ in episode_slices(data):
            rows = data.table.column("language_persistent").slice(start, 1).to_pylist()[0] or []
            out[episode] = [r.get("content") for r in rows if r.get("style") == "task_aug"]
    return out


def _check_entry_sentences(entry: dict, task_aug: list[str] | None, out: Collector) -> None:
    from lerobot_lang.language.catalog import ObjectSpec
    from lerobot_lang.language.parser import parse_command

    episode, spec = entry.get("episode_index"), entry.get("spec") or {}
    if not isinstance(spec.get("scene"), list) or "target_index" not in spec:
        out.add("task_spec", NOTE, EPISODES_FILE, "spec", "no scene/target_index in the spec: sentences not "
                "resolved", episode=episode, kind="no_scene")
        return
    try:
        scene = [ObjectSpec(o["kind"], o["color"], o.get("size"), o.get("shape")) for o in spec["scene"]]
    except (KeyError, TypeError) as error:
        out.add("task_spec", ERROR, EPISODES_FILE, "spec.scene", f"malformed object: {error}", episode=episode)
        return
    expected = (spec.get("action"), spec.get("target_index"), spec.get("bowl_index"), spec.get("amount"))
    # A recorded human sentence (e.g. LP's `voice`) that the builder already reported as read
    # differently from the recorded target stays a warning here: the data is kept, not rejected.
    task_severity = WARNING if (entry.get("info") or {}).get("warnings") else ERROR
    sentences = [("task", entry.get("task"))]
    sentences += [("task_aug row", text) for text in (task_aug if task_aug is not None else entry.get("task_aug", []))]
    for field_, sentence in sentences:
        severity = task_severity
        try:
            parsed = parse_command(sentence or "", scene)
        except ValueError as error:
            out.add("task_spec", severity, EPISODES_FILE, field_, f"{sentence!r} does not parse: {error}",
                    episode=episode)
            continue
        got = (parsed.action, parsed.target_index, parsed.bowl_index, parsed.amount)
        if got != expected:
            out.add("task_spec", severity, EPISODES_FILE, field_, f"{sentence!r} means (action, target_index, "
                    f"bowl_index, amount) = {got}, the spec says {expected}", episode=episode)
    for interjection in entry.get("interjections", []):
        _check_interjection(interjection.get("text", ""), scene, expected, episode, out)


def _check_interjection(text: str, scene, expected: tuple, episode: int, out: Collector) -> None:
    """A counter-order keeps the action and names another object (its new spec is not recorded)."""
    from lerobot_lang.language.parser import parse_command

    try:
        parsed = parse_command(text, scene)
    except ValueError as error:
        out.add("task_spec", ERROR, EPISODES_FILE, "interjections", f"{text!r} does not parse: {error}",
                episode=episode)
        return
    targets = (parsed.target_index, parsed.bowl_index)
    if parsed.action != expected[0] or not parsed.is_interjection or targets == expected[1:3]:
        out.add("task_spec", ERROR, EPISODES_FILE, "interjections", f"{text!r} should be a counter-order "
                f"(no/wait/instead) for another {expected[0]} target; it parses to {parsed}", episode=episode)
