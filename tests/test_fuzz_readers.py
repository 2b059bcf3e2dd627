"""Property-based fuzzing (hypothesis, bounded examples) of the two raw readers and the sentence parser:
whatever a careless exporter writes, a reader returns a valid record or raises its one-line input
error (``SourceError``, exit 2 in the CLI) naming the file and field, and nothing else."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from dataset_builders import FLOAT32_MAX
from dataset_builders.asor import Demo, read_joints
from dataset_builders.languagepolicies import SourceError, SubtaskFile, subtask_record
from lerobot_lang.language import parse_command
from lerobot_lang.language.catalog import all_bowls, all_cups

SAMPLE = Path("/work/shared/fixtures/languagepolicies_sample")
PICK = SAMPLE / "0grm2RA9ZnK_1.json"
FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
FUZZ_LP = settings(FUZZ, max_examples=20)  # each example writes and parses LP's 1.6 MB JSON (its image)
pytestmark = pytest.mark.skipif(not PICK.is_file(), reason=f"LP sample fixture missing: {PICK}")

JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**40), 2**40) | st.floats(allow_nan=False, allow_infinity=False)
    | st.sampled_from([1e308, -1e308, -1, 0, 1, 3, 21, 255, 256, 3.5e38]) | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=4), children, max_size=3),
    max_leaves=12,
)
NUMBERS = st.sampled_from([1e308, -1e308, 3.5e38, -1, 0, 0.5, 255, 256, 10**30, True, "1", None])


@pytest.fixture(scope="module")
def sample() -> dict:
    return json.loads(PICK.read_text())


def mutate(data: dict, how: str, key: str, value, row: int, keep: int) -> dict:
    """One careless-exporter edit of ``key``: replace it, drop it, put a number into it, or cut its rows."""
    data = copy.deepcopy(data)
    if how == "replace":
        data[key] = value
    elif how == "drop":
        data.pop(key, None)
    elif how == "cell" and isinstance(data.get(key), list) and data[key]:
        cells = data[key]
        i = row % len(cells)
        if isinstance(cells[i], list) and cells[i]:
            cells[i][row % len(cells[i])] = value
        else:
            cells[i] = value
    elif how == "rows" and isinstance(data.get(key), list):
        data[key] = data[key][:keep]
    return data


def read(tmp_path: Path, data: dict):
    path = tmp_path / "0grm2RA9ZnK_1.json"
    path.write_text(json.dumps(data))
    return subtask_record(SubtaskFile(path, path.name, "0grm2RA9ZnK", "pick", None))


@FUZZ_LP
@given(how=st.sampled_from(["replace", "drop", "cell", "rows"]),
       key=st.sampled_from(["voice", "trajectory", "state/raw", "ints", "floats", "target/id", "target/type",
                            "amount", "phase", "name", "image", "state/dict"]),
       value=JSON_VALUES | NUMBERS, row=st.integers(0, 400), keep=st.integers(0, 3))
def test_the_lp_reader_returns_a_valid_record_or_one_source_error(tmp_path, sample, how, key, value, row, keep):
    data = mutate(sample, how, key, value, row, keep)
    try:
        record = read(tmp_path, data)
    except SourceError as error:
        message = str(error)
        assert message.startswith(str(tmp_path)) and "\n" not in message
        return
    for name, array in record.frames.items():
        assert array.dtype == np.float32 and np.isfinite(array).all() and len(array) >= 1, name
    assert record.spec["target"]["kind"] == "cup"  # a pick's target is a cup, whatever its id said


@pytest.mark.parametrize(("key", "value", "fragment"), [
    ("state/raw", 1e308, "field 'state/raw' has a value in row 3 beyond float32's range"),
    ("trajectory", -3.5e38, "field 'trajectory' has a value in row 3 beyond float32's range"),
    ("target/id", -1, "field 'target/id' is -1; LP's cup ids are 1..3"),
    ("amount", 1e308, "field 'amount' must be a pour angle in degrees"),
])
def test_the_three_reported_input_classes_get_a_named_field(tmp_path, sample, key, value, fragment):
    data = copy.deepcopy(sample)
    if isinstance(data[key], list):
        data[key][3][2] = value
    else:
        data[key] = value
    with pytest.raises(SourceError, match=fragment.replace("(", r"\(").replace(".", r"\.")):
        read(tmp_path, data)


@FUZZ
@given(joints=hnp.arrays(dtype=st.sampled_from([np.float64, np.float32, np.int64, np.bool_]),
                         shape=hnp.array_shapes(min_dims=1, max_dims=3, min_side=0, max_side=12)))
def test_the_asor_joint_reader_returns_valid_rows_or_one_source_error(tmp_path, joints):
    folder = tmp_path / "1"
    folder.mkdir(exist_ok=True)
    np.save(folder / "7-joints.npy", joints)
    demo = Demo(task=1, dem="7", sentence="pick up the red cup", annotation="1_task_annotation.csv")
    try:
        rows = read_joints(tmp_path, demo)
    except SourceError as error:
        assert "7-joints.npy" in str(error) and "\n" not in str(error)
        return
    assert rows.ndim == 2 and np.isfinite(rows).all() and (np.abs(rows) <= FLOAT32_MAX).all()
    assert (np.diff(rows[:, 0]) > 0).all() and (rows[:, 1] == 1).all()


@FUZZ
@given(sentence=st.text(max_size=40) | st.lists(st.sampled_from(
    ["pick", "up", "lift", "the", "red", "green", "blue", "cup", "pour", "a", "little", "all", "into", "large",
     "small", "square", "round", "yellow", "pink", "bowl", "it", "and", "then", "push", "grail", "dish", "!", ""]),
    max_size=10).map(" ".join))
def test_the_sentence_parser_parses_or_raises_value_error(sentence):
    scene = [all_cups()[0], all_cups()[2], all_bowls()[3], all_bowls()[12]]
    try:
        parsed = parse_command(sentence, scene)
    except ValueError as error:
        assert str(error)
        return
    assert parsed.action in ("pick", "pour", "pick_pour", "push")
    assert 0 <= parsed.target_index < len(scene) and parsed.bowl_index in (None, *range(len(scene)))


IMAGE_HEAD = b'"image": [[[0, 0, 0]'  # the sample's first pixel, as LP's exporter writes it


@pytest.mark.parametrize("edit", [
    b"", b"[[[7, 0, 0]", b"[[[007, 0, 0]", b"[[[0.0, 0, 0]", b"[[[-1, 0, 0]", b"[[[256, 0, 0]",
    b"[[[18446744073709551621, 0, 0]", b"[[[0 ,0,0]", b"[[[1 2, 0, 0]", b"[[[0, 0]", b"[[[0, 0, 0, 0]",
    b"[[[, 0, 0]", b"[[[\n0,\t0, 0]",
])
@pytest.mark.parametrize("wrapper", ["top", "nested", "duplicate"])
def test_numpys_image_path_reads_what_the_ordinary_parse_reads(tmp_path, edit, wrapper):
    """``load_json`` cuts LP's image out of the text for numpy (issue 17's converter speed); on any edit of
    the image's text, and with the key nested or repeated, the record (or the error) is the ordinary parse's."""
    from dataset_builders import languagepolicies as lp

    text = PICK.read_bytes()
    assert IMAGE_HEAD in text
    if edit:
        text = text.replace(IMAGE_HEAD, b'"image": ' + edit, 1)
    if wrapper == "nested":
        text = text.replace(b'"image": ', b'"meta": {"image": 0}, "image": ', 1)
    elif wrapper == "duplicate":
        text = text.replace(b'"image": ', b'"image": [[[1, 2, 3]]], "image": ', 1)
    path = tmp_path / PICK.name
    path.write_bytes(text)
    source = SubtaskFile(path, path.name, "0grm2RA9ZnK", "pick", None)

    def outcome(data_of):
        try:
            data = data_of()
            return "ok", lp.check_image(data, source), {k: v for k, v in data.items() if k != "image"}
        except SourceError as error:
            return "error", str(error), None

    fast = outcome(lambda: lp.load_json(path))
    try:
        ordinary = outcome(lambda: lp.orjson.loads(text))
    except lp.orjson.JSONDecodeError:
        ordinary = outcome(lambda: lp._load_json_slowly(path, text))
    assert fast[0] == ordinary[0]
    if fast[0] == "ok":
        np.testing.assert_array_equal(fast[1], ordinary[1])
        assert fast[2] == ordinary[2]
    else:
        assert fast[1] == ordinary[1]
    if not edit and wrapper == "top":  # the file as LP writes it does take the fast path
        assert lp._with_image_read_by_numpy(text) is not None
