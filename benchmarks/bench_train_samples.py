"""Training samples/s of every image policy beside LeRobot's ACT, in one run on one core (issue 15, item 3).

Each arm is an unmodified ``lerobot-train`` on the same small ``build sim`` pick set (the ASOR types on
its ``augment asor-clutter`` copy), frames read through the decoded-frame cache
(``--dataset.video_backend=frame_cache``), one torch thread, ``num_workers=0`` (``--num-workers N``: N
loader processes, e.g. on the second core). It trains for
``--steps`` steps and logs every ``--log-every``; the rate is lerobot's own: ``batch_size /
(updt_s + data_s)``, averaged over the log windows after the first (warm-up). A sample is one
training item of lerobot's sampler: one frame (with its delta frames: FCVN's t-1, the VAE-GAN
family's window of ``sequence_length`` frames).

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_train_samples.py [--preset cpu|default|both] [--arms fcvn_attention,act]

``--processes 1,2`` also runs every arm as ``accelerate launch --multi_gpu --num_processes 2 lerobot-train
... --policy.device=cpu`` (DDP over gloo, one core per process; issue 17; accelerate's ``--cpu`` launcher
runs one process): its rate counts the samples of both processes,
``batch_size * processes / (updt_s + data_s)`` of the main process.

Arms read their config from ``configs/train/<type>_tabletop_pick_cpu.yaml`` (the CPU preset; ``--preset
default``: ``configs/train/<type>_tabletop_pick.yaml``, the sizes before the presets). The dataset is
built at 64x64 (the presets' size; the default FCVN resizes to its 128, the default VAE-GAN family
trains at 64x64). Prints one JSON line per arm and
a Markdown table at the end, with each arm's loading ratio (issue 15, item 2: samples loaded per second
over training samples/s). ``--image-storage video,png`` runs every arm on both storages of the same build.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
ARMS = ("fcvn_language", "fcvn_attention", "vaegan_mdn", "tfa", "asor_ia", "asor_ea", "rvlnbert", "act")
OTHER_ARMS = ("languagepolicies",)  # not an image policy (a sample is one episode); --arms languagepolicies
CONFIG_TYPE = {"fcvn_language": "fcvn", "fcvn_attention": "fcvn", "languagepolicies": "lp"}
EXTRA = {"fcvn_language": ["--policy.conditioning=language"], "fcvn_attention": ["--policy.conditioning=attention"]}
ASOR_DATA = {"asor_ia", "asor_ea"}
# LeRobot's ACT as its own docs train it, with the backbone from scratch (no weights download here).
ACT_FLAGS = ["--policy.type=act", "--policy.pretrained_backbone_weights=null", "--policy.device=cpu",
             "--policy.push_to_hub=false", "--num_workers=0"]
LOG = re.compile(r"step:\S+ .*?updt_s:(?P<updt>[\d.]+) data_s:(?P<data>[\d.]+)")


def config_path(arm: str, preset: str) -> Path | None:
    if arm == "act":
        return None
    suffix = {"cpu": "_cpu", "default": ""}[preset]
    path = REPO / "configs" / "train" / f"{CONFIG_TYPE.get(arm, arm)}_tabletop_pick{suffix}.yaml"
    return path if path.is_file() else REPO / "configs" / "train" / f"{CONFIG_TYPE.get(arm, arm)}_tabletop_pick.yaml"


def train_rate(arm: str, preset: str, data: Path, side: int, steps: int, log_every: int, batch: int | None,
               out: Path, workers: int | None = None, processes: int = 1) -> dict:
    """Run ``lerobot-train`` for ``steps`` steps; lerobot's logged samples/s after the first log window."""
    config = config_path(arm, preset)
    launch = [] if processes == 1 else [str(BIN / "accelerate"), "launch", "--multi_gpu", "--num_processes", str(processes),
                                        "--num_machines", "1", "--mixed_precision", "no", "--dynamo_backend", "no",
                                        "--main_process_port", str(_free_port())]
    argv = [*launch, str(BIN / "lerobot-train"), f"--dataset.repo_id=local/{data.name}", f"--dataset.root={data}",
            "--dataset.video_backend=frame_cache", f"--steps={steps}", f"--log_freq={log_every}",
            "--save_checkpoint=false", "--env_eval_freq=0", "--seed=1000", f"--output_dir={out}"]
    argv += ACT_FLAGS + [f"--batch_size={batch or 8}"] if config is None else [f"--config_path={config}"]
    argv += EXTRA.get(arm, [])
    if batch is not None and config is not None:
        argv.append(f"--batch_size={batch}")
    if workers is not None:
        argv += [f"--num_workers={workers}"]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1", "MUJOCO_GL": "egl"}
    started = time.perf_counter()
    run = subprocess.run(argv, check=False, capture_output=True, text=True, env=env, cwd=REPO, timeout=1800)
    wall = time.perf_counter() - started
    windows = [(float(m["updt"]), float(m["data"])) for m in LOG.finditer(run.stdout + run.stderr)]
    if run.returncode != 0 or len(windows) < 2:
        tail = (run.stdout + run.stderr)[-3000:]
        raise SystemExit(f"{arm} ({preset}): lerobot-train exited {run.returncode} with {len(windows)} log windows\n{tail}")
    used = batch or _config_batch(config)
    updt = sum(u for u, _ in windows[1:]) / len(windows[1:])
    data_s = sum(d for _, d in windows[1:]) / len(windows[1:])
    return {"arm": arm, "preset": preset, "side": side, "batch_size": used, "processes": processes,
            "updt_ms": round(updt * 1e3, 1), "data_ms": round(data_s * 1e3, 1),
            "samples_per_s": round(used * processes / (updt + data_s), 1),
            "steps": steps, "num_workers": workers or 0, "wall_s": round(wall, 1),
            "config": str(config.relative_to(REPO)) if config else "act"}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _config_batch(config: Path | None) -> int:
    if config is None:
        return 8
    match = re.search(r"^batch_size:\s*(\d+)", config.read_text(), re.MULTILINE)
    return int(match[1]) if match else 8


def build_data(root: Path, episodes: int, side: int, storage: str = "video") -> tuple[Path, Path]:
    """The pick build (``build sim --image-storage storage``) and its ASOR copy, under ``root``."""
    name = f"pick_{side}" if storage == "video" else f"pick_{side}_{storage}"  # the video name as earlier --keep runs
    data, asor = root / name, root / f"{name}_asor"
    if (asor / "meta" / "info.json").is_file():  # kept by an earlier --keep run
        return data, asor
    lerobot_lang = str(BIN / "lerobot-lang")
    subprocess.run([lerobot_lang, "build", "sim", "--task", "pick", "--episodes", str(episodes), "--seed", "0",
                    "--out", str(data), "--camera-size", f"{side}x{side}", "--image-storage", storage],
                   check=True, capture_output=True)
    subprocess.run([lerobot_lang, "augment", "asor-clutter", "--root", str(data), "--out", str(asor), "--sprites", "sim",
                    "--seed", "0"], check=True, capture_output=True)
    return data, asor


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", choices=("cpu", "default", "both"), default="cpu")
    parser.add_argument("--arms", default=",".join(ARMS), help=f"comma-separated from {', '.join(ARMS + OTHER_ARMS)}")
    parser.add_argument("--processes", default="1", help="comma-separated process counts, e.g. 1,2 (accelerate launch)")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--log-every", type=int, default=20)
    parser.add_argument("--batch-size", type=int, default=None, help="override every arm's batch size")
    parser.add_argument("--keep", type=Path, default=None, help="build the datasets here and keep them")
    parser.add_argument("--image-storage", default="video",
                        help="comma-separated build sim --image-storage values, e.g. video,png: every arm on each")
    parser.add_argument("--num-workers", type=int, default=None,
                        help="lerobot-train's --num_workers for every arm (default: the config's, 0)")
    args = parser.parse_args()
    presets = ("cpu", "default") if args.preset == "both" else (args.preset,)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        os.environ.setdefault("LEROBOT_LANG_FRAME_CACHE", str(Path(tmp) / "frame_cache"))
        root = args.keep or Path(tmp)
        built: dict[tuple[int, str], tuple[Path, Path]] = {}
        side = 64
        for preset, arm, storage in itertools.product(presets, args.arms.split(","), args.image_storage.split(",")):
            if (side, storage) not in built:
                built[side, storage] = build_data(root, args.episodes, side, storage)
            data = built[side, storage][1] if arm in ASOR_DATA else built[side, storage][0]
            for processes in map(int, args.processes.split(",")):
                row = train_rate(arm, preset, data, side, args.steps, args.log_every, args.batch_size,
                                 Path(tmp) / f"train_{preset}_{arm}_{storage}_{processes}", args.num_workers, processes)
                row["storage"] = storage
                print(json.dumps(row), flush=True)
                rows.append(row)
    print(markdown_table(rows))


def markdown_table(rows: list[dict]) -> str:
    """The rows as a Markdown table; ``loading ×``: samples loaded per second (batch / data time) over
    the arm's training samples/s, the ratio issue 15's item 2 sets at >= 5."""
    lines = ["| type | preset | storage | frames | batch | processes | workers | update ms | data ms | samples/s | loading × |",
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        ratio = (r["updt_ms"] + r["data_ms"]) / r["data_ms"] if r["data_ms"] else float("inf")
        lines.append(f"| {r['arm']} | {r['preset']} | {r['storage']} | {r['side']}² | {r['batch_size']} | {r['processes']} | "
                     f"{r['num_workers']} | {r['updt_ms']} | {r['data_ms']} | {r['samples_per_s']} | {ratio:.1f} |")
    return "\n" + "\n".join(lines)


if __name__ == "__main__":
    main()
