"""Copy a trained LanguagePolicies checkpoint into the package (``lerobot_lang/checkpoints/lp_pick_pour``)
with its provenance: the training command, data, date, machine and the bench results it was scored with.

    .venv/bin/python benchmarks/ship_lp_checkpoint.py \\
      --checkpoint outputs/train/lp_pp2500_onehot/checkpoints/last/pretrained_model \\
      --bench outputs/bench/lp_pp2500_onehot/results.json --train-log logs/train_lp_pp2500_onehot.log \\
      --data data/pp2500 --training "50 CPU-minutes on one core" --command "..."

Only lerobot's inference files are copied (config, weights, processors), not ``train_config.json``
(it names local paths); the MiniLM table is not in the weights (the policy reads it from its package).
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import shutil
from datetime import UTC, datetime
from pathlib import Path

from lerobot_lang.checkpoints import PROVENANCE_FILE, SHIPPED_LP

INFERENCE_FILES = ("config.json", "model.safetensors", "policy_preprocessor*", "policy_postprocessor*")
SUMMARY_KEYS = ("Pick", "Pour", "Seq", "Dtc", "Att")


def saved_step(checkpoint: Path, train_log: Path) -> int | None:
    """The checkpoint's optimizer step: lerobot's ``training_state/training_step.json`` beside
    ``pretrained_model``, else the last ``step:N[K|M]`` lerobot-train logged (it abbreviates 1000 as 1K)."""
    state = checkpoint.parent / "training_state" / "training_step.json"
    if state.is_file():
        return int(json.loads(state.read_text())["step"])
    steps = re.findall(r"step:(\d+(?:\.\d+)?)([KMB]?)\b", train_log.read_text(errors="replace"))
    if not steps:
        return None
    number, suffix = steps[-1]
    return round(float(number) * {"": 1, "K": 1e3, "M": 1e6, "B": 1e9}[suffix])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", type=Path, required=True)
    parser.add_argument("--bench", type=Path, required=True, help="the checkpoint's `lerobot-lang bench lp` results.json")
    parser.add_argument("--train-log", type=Path, required=True)
    parser.add_argument("--data", type=Path, required=True, help="the training dataset (its build.json is recorded)")
    parser.add_argument("--training", required=True, help='how long it trained, e.g. "55 CPU-minutes on one core"')
    parser.add_argument("--command", required=True, help="the training command line")
    parser.add_argument("--machine", default="the project's 2-core CPU machine (AMD EPYC, 24 GiB, no GPU)")
    parser.add_argument("--out", type=Path, default=SHIPPED_LP)
    args = parser.parse_args()

    bench = json.loads(args.bench.read_text())
    build = json.loads((args.data / "meta" / "lerobot_lang" / "build.json").read_text())
    shutil.rmtree(args.out, ignore_errors=True)
    args.out.mkdir(parents=True)
    for pattern in INFERENCE_FILES:
        for path in sorted(args.checkpoint.glob(pattern)):
            shutil.copy2(path, args.out / path.name)
    benign = bench["protocols"]["benign"]
    provenance = {
        "command": args.command,
        "data": f"{build['command']} ({build['total_episodes']} episodes, {build['total_frames']} frames, "
                f"catalog_version {build.get('catalog_version')})",
        "date": datetime.now(UTC).strftime("%Y-%m-%d"),
        "machine": f"{args.machine}; Python {platform.python_version()}",
        "training": f"{args.training}, {saved_step(args.checkpoint, args.train_log)} steps",
        "bench_command": bench["command"],
        "metrics": bench["protocols"],
        "summary": f"{benign['episodes']} unseen pick_pour scenes: "
                   + ", ".join(f"{k} {benign[k]:.2f}" for k in SUMMARY_KEYS if k in benign),
    }
    (args.out / PROVENANCE_FILE).write_text(json.dumps(provenance, indent=1, default=float) + "\n")
    size = sum(p.stat().st_size for p in args.out.iterdir())
    print(f"shipped {args.checkpoint} -> {args.out} ({size / 1e6:.2f} MB): {provenance['summary']}")


if __name__ == "__main__":
    main()
