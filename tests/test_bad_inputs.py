"""A corpus of bad inputs for the three builders: each is one stderr line naming file and field, exit 2,
nothing written (or, where documented, a counted skip/warning)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
from conftest import run_cli
from test_build_asor import make_asor_tree

SAMPLE = Path("/work/shared/fixtures/languagepolicies_sample")
PICK = "0grm2RA9ZnK_1.json"
LEROBOT_LANG = Path(sys.executable).parent / "lerobot-lang"

pytestmark = pytest.mark.skipif(not SAMPLE.is_dir(), reason=f"LP sample fixture missing: {SAMPLE}")


@pytest.fixture(scope="module")
def pick() -> dict:
    return json.loads((SAMPLE / PICK).read_text())


def assert_one_line_error(code: int, err: str, *fragments: str) -> None:
    """Exit 2 and one stderr line besides the progress bar of a build that had started."""
    assert code == 2, err
    lines = [line for line in err.replace("\r", "\n").splitlines() if line.strip() and not line.startswith("episodes:")]
    assert len(lines) == 1 and err.endswith(lines[0] + "\n"), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


def assert_nothing_written(parent: Path) -> None:
    assert not (parent / "ds").exists()
    assert not [p for p in parent.iterdir() if ".partial-" in p.name]


# ---------------------------------------------------------------- LanguagePolicies


def with_field(key, value):
    return lambda data: {**data, key: value}


def without(key):
    return lambda data: {k: v for k, v in data.items() if k != key}


def raw_row_change(row: int, column: int, value):
    def change(data):
        rows = list(data["state/raw"])
        rows[row] = [*rows[row][:column], value, *rows[row][column + 1 :]]
        return {**data, "state/raw": rows}

    return change


LP_JSON_CASES = {
    "missing voice": (without("voice"), "missing field 'voice'"),
    "missing state/raw": (without("state/raw"), "missing field 'state/raw'"),
    "missing image": (without("image"), "missing field 'image'"),
    "missing ints": (without("ints"), "missing field 'ints'"),
    "missing target/id": (without("target/id"), "missing field 'target/id'"),
    "state/raw 31 columns": (lambda d: {**d, "state/raw": [r[:31] for r in d["state/raw"]]}, "field 'state/raw' has shape [122, 31]"),
    "state/raw ragged": (lambda d: {**d, "state/raw": [d["state/raw"][0], d["state/raw"][1][:5]]}, "field 'state/raw' is not a rectangular"),
    "state/raw empty": (with_field("state/raw", []), "field 'state/raw' has shape [0]"),
    "state/raw string value": (raw_row_change(3, 2, "x"), "field 'state/raw' must hold only numbers"),
    "state/raw not a list": (with_field("state/raw", {"a": 1}), "field 'state/raw' is dict, expected a list"),
    "voice empty": (with_field("voice", ""), "field 'voice' is an empty sentence"),
    "voice blank": (with_field("voice", "   "), "field 'voice' is an empty sentence"),
    "voice non-ASCII": (with_field("voice", "lift the grail \u00e9"), "field 'voice' has a non-ASCII character"),
    "voice a number": (with_field("voice", 3), "field 'voice' is int, expected a string"),
    "image wrong size": (with_field("image", np.zeros((10, 10, 3), int).tolist()), "field 'image' has shape [10, 10, 3]"),
    "image values over 255": (lambda d: {**d, "image": [[[300, 0, 0]] * 569] * 320}, "field 'image' must hold integers 0..255"),
    "ints count mismatch": (with_field("ints", [1, 1, 19]), "field 'ints' [1, 1, 19] must be"),
    "ints unknown cup id": (with_field("ints", [1, 1, 19, 9]), "field 'ints' has an unknown cup id 9"),
    "floats too short": (with_field("floats", [0.1, 0.2]), "field 'floats' must be 6 finite numbers"),
    "target/id not in scene": (with_field("target/id", 2), "field 'target/id' 2 names 0 cups"),
    "target/type wrong for pick": (with_field("target/type", "bowl"), "field 'target/type' is 'bowl'; a pick targets a cup"),
    "phase contradicts file name": (with_field("phase", 1), "field 'phase' is 1, the file name says pick"),
    "phase boolean": (with_field("phase", True), "field 'phase' is bool"),
    "name contradicts file name": (with_field("name", "other"), "field 'name' is 'other'"),
    "amount negative": (with_field("amount", -5), "field 'amount' must be a pour angle in degrees, 0 < amount <= 360"),
    "amount a string": (with_field("amount", "some"), "field 'amount' is str"),
    "trajectory wrong width": (lambda d: {**d, "trajectory": [r[:6] for r in d["trajectory"]]}, "field 'trajectory' has shape [121, 6]"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(LP_JSON_CASES))
def test_lp_bad_field_is_one_line_naming_file_and_field(case, pick, tmp_path, capsys):
    change, message = LP_JSON_CASES[case]
    src = tmp_path / "src"
    src.mkdir()
    (src / PICK).write_text(json.dumps(change(pick)))
    code, _, err = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, f"{src / PICK}: ", message)
    assert_nothing_written(tmp_path)


LP_BYTES_CASES = {
    "truncated JSON": (lambda text: text[: len(text) // 2], "invalid JSON (line 1, column"),
    "zero-byte file": (lambda text: b"", "invalid JSON (line 1, column 1: Expecting value)"),
    "top-level list": (lambda text: b"[1, 2]", "expected a JSON object, got list"),
    "NaN in state/raw": (lambda text: text.replace(b"[[1.8326314687728882", b"[[NaN", 1), "invalid JSON number NaN"),
    "Infinity in trajectory": (lambda text: text.replace(b'"trajectory": [[', b'"trajectory": [[Infinity, ', 1), "Infinity"),
    "not UTF-8": (lambda text: b'{"voice": "\xff"}', "not UTF-8 text"),
}


@pytest.mark.parametrize("case", sorted(LP_BYTES_CASES))
def test_lp_broken_file_is_one_line(case, tmp_path, capsys):
    change, message = LP_BYTES_CASES[case]
    src = tmp_path / "src"
    src.mkdir()
    text = (SAMPLE / PICK).read_bytes()
    (src / PICK).write_bytes(change(text))
    code, _, err = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, f"{src / PICK}: ", message)
    assert_nothing_written(tmp_path)


def test_lp_bad_second_file_fails_the_whole_build_and_writes_nothing(pick, tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    (src / PICK).write_text(json.dumps(pick))
    (src / "zz_1.json").write_text(json.dumps({**pick, "name": "zz", "voice": ""}))
    code, _, err = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, "zz_1.json: field 'voice' is an empty sentence")
    assert_nothing_written(tmp_path)


def test_lp_symlink_out_of_src_is_refused(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    (src / PICK).symlink_to(SAMPLE / PICK)
    code, _, err = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, f"{src / PICK}: symlink points outside --src")
    assert_nothing_written(tmp_path)


def test_lp_symlinked_folder_out_of_src_is_refused(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    (src / "more").symlink_to(SAMPLE, target_is_directory=True)
    code, _, err = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, f"{src / 'more'}: symlink points outside --src")


def test_lp_source_without_subtask_files(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    (src / "val_result.json").write_text("{}")
    code, _, err = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, f"--src {src}: no LanguagePolicies sub-task files")
    code, _, err = run_cli(["build", "languagepolicies", "--src", src / "nope", "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, "nope: not a directory")


def test_lp_other_json_is_a_counted_skip(pick, tmp_path, capsys):
    src = tmp_path / "src"
    (src / "sub").mkdir(parents=True)
    (src / "sub" / PICK).write_text(json.dumps(pick))
    (src / "val_result.json").write_text("not even json")
    code, out, _ = run_cli(["build", "languagepolicies", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert code == 0 and "wrote 1 LanguagePolicies episodes" in out and "skipped 1 other .json" in out


def test_lp_bad_flags(tmp_path, capsys):
    code, _, err = run_cli(["build", "languagepolicies", "--src", SAMPLE, "--out", tmp_path / "ds", "--fps", "0"], capsys)
    assert_one_line_error(code, err, "fps must be an integer >= 1, got fps=0")
    code, _, err = run_cli(["build", "languagepolicies", "--src", SAMPLE, "--out", tmp_path / "ds", "--workers", "0"], capsys)
    assert_one_line_error(code, err, "workers must be an integer >= 1, got 0")
    code, _, err = run_cli(["build", "languagepolicies", "--src", SAMPLE, "--out", tmp_path / "ds", "--fps", "x"], capsys)
    assert_one_line_error(code, err, "argument --fps: invalid int value: 'x'")


# ---------------------------------------------------------------- ASOR


def npy_zero_bytes(src):
    (src / "5001" / "1-joints.npy").write_bytes(b"")


def npy_shape(src):
    np.save(src / "5001" / "1-joints.npy", np.zeros((5, 9)))


def npy_nan(src):
    joints = np.load(src / "5001" / "1-joints.npy")
    joints[2, 5] = np.nan
    np.save(src / "5001" / "1-joints.npy", joints)


def npy_out_of_order(src):
    joints = np.load(src / "5001" / "1-joints.npy")
    joints[[2, 3], 0] = joints[[3, 2], 0]
    np.save(src / "5001" / "1-joints.npy", joints)


def npy_pickled_objects(src):
    np.save(src / "5001" / "1-joints.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)


def npy_wrong_task(src):
    joints = np.load(src / "5001" / "1-joints.npy")
    joints[0, 1] = 5002
    np.save(src / "5001" / "1-joints.npy", joints)


def npy_missing(src):
    (src / "5001" / "2-joints.npy").unlink()


def csv_line(text):
    return lambda src: (src / "5001_task_annotation.csv").write_text(text)


def jpg_wrong_size(src):
    folder = src / "5001" / "1" / "robot" / "camera-1"
    cv2.imwrite(str(sorted(folder.iterdir())[3]), np.zeros((40, 40, 3), np.uint8))


def jpg_corrupt(src):
    folder = src / "5001" / "1" / "robot" / "camera-2"
    sorted(folder.iterdir())[1].write_bytes(b"\xff\xd8 not a jpeg")


def jpg_bad_name(src):
    folder = src / "5001" / "1" / "robot" / "camera-1"
    cv2.imwrite(str(folder / "frame.jpg"), np.zeros((32, 48, 3), np.uint8))


def camera_symlink_outside(src):
    outside = src.parent / "elsewhere"
    outside.mkdir()
    (src / "5001" / "1" / "robot" / "camera-1").rename(outside / "camera-1")
    (src / "5001" / "1" / "robot" / "camera-1").symlink_to(outside / "camera-1", target_is_directory=True)


def robot_missing(src):
    for path in sorted((src / "5002" / "3" / "robot").rglob("*"), reverse=True):
        path.unlink() if path.is_file() else path.rmdir()
    (src / "5002" / "3" / "robot").rmdir()


def no_matching_images(src):
    joints = np.load(src / "5001" / "1-joints.npy")
    joints[:, 0] += 10_000_000
    np.save(src / "5001" / "1-joints.npy", joints)


def no_annotations(src):
    for path in src.glob("*_task_annotation.csv"):
        path.unlink()


def camera_set_differs(src):
    (src / "5001" / "2" / "robot" / "camera-2").rename(src / "5001" / "2" / "robot" / "camera-9")


ASOR_CASES = {
    "zero-byte npy": (npy_zero_bytes, "5001/1-joints.npy: not a readable .npy array"),
    "npy 9 columns": (npy_shape, "5001/1-joints.npy: expected numeric rows [timestamp, task, user, 7 commands]"),
    "npy NaN": (npy_nan, "5001/1-joints.npy: row 2 has a non-finite value"),
    "timestamps out of order": (npy_out_of_order, "5001/1-joints.npy: column 'timestamp' does not increase at row 3"),
    "npy pickled objects": (npy_pickled_objects, "5001/1-joints.npy: not a readable .npy array"),
    "npy task column": (npy_wrong_task, "5001/1-joints.npy: column 'task' is not 5001 in row 0"),
    "npy missing": (npy_missing, "5001/2-joints.npy: missing (demo 2 of 5001_task_annotation.csv)"),
    "unknown object": (csv_line("pick-up white cat,1\n"), "5001_task_annotation.csv: row 1: the sentence 'pick-up white cat'"),
    "wrong verb for task": (csv_line("push white towel,1\n"), "5001_task_annotation.csv: row 1: the sentence 'push white towel'"),
    "empty sentence": (csv_line(",1\n"), "5001_task_annotation.csv: row 1: the sentence '' must be non-empty ASCII"),
    "non-ASCII sentence": (csv_line("pick-up white t\u00f6wel,1\n"), "must be non-empty ASCII"),
    "row without demos": (csv_line("pick-up white towel\n"), "5001_task_annotation.csv: row 1 ('pick-up white towel') names no demo ids"),
    "demo id with a path": (csv_line("pick-up white towel,../1\n"), "demo id '../1' is not a folder name"),
    "demo annotated twice": (csv_line("pick-up white towel,1\npick-up red bowl,1\n"), "demo 1 is annotated twice"),
    "image of the wrong size": (jpg_wrong_size, "image is 40x40, the camera's others 48x32"),
    "corrupt jpg": (jpg_corrupt, "camera-2/"),
    "image name not a timestamp": (jpg_bad_name, "camera-1/frame.jpg: image names must be timestamps"),
    "camera symlink outside src": (camera_symlink_outside, "points outside --src"),
    "robot folder missing": (robot_missing, "5002/3/robot: missing (demo 3 of 5002_task_annotation.csv)"),
    "no image near any row": (no_matching_images, "5001/1-joints.npy: no joint row has an image in every camera"),
    "no annotation csv": (no_annotations, "no <task>_task_annotation.csv file"),
    "camera set differs": (camera_set_differs, "cameras (1, 9) differ from the first demo's (1, 2)"),
}  # fmt: skip


@pytest.mark.parametrize("case", sorted(ASOR_CASES))
def test_asor_bad_input_is_one_line_naming_file_and_field(case, tmp_path, capsys):
    damage, message = ASOR_CASES[case]
    src = make_asor_tree(tmp_path / "src")
    damage(src)
    code, _, err = run_cli(["build", "asor", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, message)
    assert_nothing_written(tmp_path)


def test_asor_corrupt_jpg_names_the_file(tmp_path, capsys):
    src = make_asor_tree(tmp_path / "src")
    jpg_corrupt(src)
    bad = sorted((src / "5001" / "1" / "robot" / "camera-2").iterdir())[1]
    code, _, err = run_cli(["build", "asor", "--src", src, "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, f"{bad}: not a readable JPEG image")


def test_asor_unannotated_demo_is_a_counted_skip(tmp_path, capsys):
    src = make_asor_tree(tmp_path / "src")
    (src / "5001" / "99" / "robot").mkdir(parents=True)
    code, out, _ = run_cli(["build", "asor", "--src", src, "--out", tmp_path / "ds", "--fps", "5"], capsys)
    assert code == 0 and "wrote 4 ASOR episodes" in out and "skipped 1 unannotated demos" in out


# ---------------------------------------------------------------- sim


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--seed", "-1"], "seed must be an integer >= 0, got -1"),
        (["--episodes", "x"], "argument --episodes: invalid int value: 'x'"),
        (["--camera-size", "0x0"], "camera_size must be (height, width)"),
    ],
)
def test_sim_bad_argument_is_one_line(extra, message, tmp_path, capsys):
    code, _, err = run_cli(["build", "sim", "--task", "pick", "--episodes", "1", "--out", tmp_path / "ds", *extra], capsys)
    assert_one_line_error(code, err, message)
    assert_nothing_written(tmp_path)


def test_sim_out_is_a_file(tmp_path, capsys):
    (tmp_path / "ds").write_text("mine")
    code, _, err = run_cli(["build", "sim", "--task", "pick", "--episodes", "1", "--out", tmp_path / "ds"], capsys)
    assert_one_line_error(code, err, f"output path {tmp_path / 'ds'} exists and is not a directory")
    assert (tmp_path / "ds").read_text() == "mine"


# ---------------------------------------------------------------- console script: no traceback


def test_console_script_prints_one_line_and_no_traceback(tmp_path):
    lp_src, asor_src = tmp_path / "lp", make_asor_tree(tmp_path / "asor")
    lp_src.mkdir()
    (lp_src / PICK).write_bytes((SAMPLE / PICK).read_bytes()[:5000])
    npy_zero_bytes(asor_src)
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    for source, src in (("languagepolicies", lp_src), ("asor", asor_src)):
        result = subprocess.run([LEROBOT_LANG, "build", source, "--src", src, "--out", tmp_path / "ds"],
                                capture_output=True, text=True, timeout=120, env=env, check=False)  # fmt: skip
        assert result.returncode == 2, result.stderr
        assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr, result.stderr
        assert result.stderr.startswith("lerobot-lang: error: ")
    assert_nothing_written(tmp_path)
