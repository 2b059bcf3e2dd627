"""The table and the training-loss figure of one ``benchmarks/three_arms.sh`` run.

    .venv/bin/python benchmarks/three_arms_report.py OUT TYPE

Writes ``OUT/results.{md,json}`` (pick success, its 95 % Wilson interval and Dtc of each arm on the unseen
scenes; also arm (c)'s base alone, ``c_base``, where it was scored: DAgger's gain over its start) and
``OUT/curves.png`` (lerobot's logged training loss of arms a, b and c's base against the step). The
loss axis is logarithmic when every loss is positive, else symmetric-log: the VAE-GAN family's loss
holds the MDN's negative log-likelihood, which goes below zero.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from lerobot_lang.metrics.intervals import wilson_interval

ARMS = ("a_bc", "b_dart", "c_base", "c_dagger")
OPTIONAL = {"c_base"}  # scored by three_arms.sh since 2026-12-24
CURVES = ("a_bc", "b_dart", "c_base")
# lerobot's log line follows tqdm's counter (the exact step); its loss has 3 decimals
STEP = re.compile(r"(\d+)/\d+ \[[^\]]*\]INFO .*? step:\S+ .*? loss:([\d.e+-]+)")


def table(out: Path, kind: str) -> str:
    rows, lines = {}, [f"| {kind} arm | pick success (unseen) [95 %] | Dtc | episodes |", "|---|---:|---:|---:|"]
    for arm in ARMS:
        path = out / "bench" / arm / "results.json"
        if arm in OPTIONAL and not path.is_file():
            continue
        scores = json.loads(path.read_text())["protocols"]["benign"]
        low, high = wilson_interval(round(scores["success"] * scores["episodes"]), scores["episodes"])
        rows[arm] = {**{k: scores.get(k) for k in ("success", "Pick", "Dtc", "episodes")}, "interval": [low, high]}
        lines.append(f"| {arm} | {scores['success']:.2f} [{low:.2f}, {high:.2f}] | {scores.get('Dtc', 0):.2f} | "
                     f"{scores['episodes']} |")
    (out / "results.json").write_text(json.dumps(rows, indent=1))
    (out / "results.md").write_text("\n".join(lines) + "\n")
    return "\n".join(lines)


def curves(out: Path, kind: str) -> None:
    losses = []
    for log in CURVES:
        path = out / "logs" / f"train_{log}.log"
        if not path.is_file():
            print(f"{path}: no training log, {log} left out of curves.png", file=sys.stderr)
            continue
        found = [(int(s), float(v)) for s, v in STEP.findall(path.read_text())]
        if found:
            plt.plot(*zip(*found, strict=True), label=log)
            losses += [v for _, v in found]
    plt.xlabel("step")
    plt.ylabel("training loss")
    if losses and min(losses) > 0:
        plt.yscale("log")
    else:
        plt.yscale("symlog", linthresh=1.0)
    plt.legend()
    plt.title(f"{kind}: training loss")
    plt.savefig(out / "curves.png", dpi=100)


def main() -> None:
    out, kind = Path(sys.argv[1]), sys.argv[2]
    print(table(out, kind))
    curves(out, kind)


if __name__ == "__main__":
    main()
