"""The table and the training-loss figure of one ``benchmarks/three_arms.sh`` run.

    .venv/bin/python benchmarks/three_arms_report.py OUT TYPE

Writes ``OUT/results.{md,json}`` (pick success and Dtc of each arm on the unseen scenes) and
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

ARMS = ("a_bc", "b_dart", "c_dagger")
CURVES = ("a_bc", "b_dart", "c_base")
# lerobot's log line follows tqdm's counter (the exact step); its loss has 3 decimals
STEP = re.compile(r"(\d+)/\d+ \[[^\]]*\]INFO .*? step:\S+ .*? loss:([\d.e+-]+)")


def table(out: Path, kind: str) -> str:
    rows, lines = {}, [f"| {kind} arm | pick success (unseen) | Dtc | episodes |", "|---|---:|---:|---:|"]
    for arm in ARMS:
        scores = json.loads((out / "bench" / arm / "results.json").read_text())["protocols"]["benign"]
        rows[arm] = {k: scores.get(k) for k in ("success", "Pick", "Dtc", "episodes")}
        lines.append(f"| {arm} | {scores['success']:.2f} | {scores.get('Dtc', 0):.2f} | {scores['episodes']} |")
    (out / "results.json").write_text(json.dumps(rows, indent=1))
    (out / "results.md").write_text("\n".join(lines) + "\n")
    return "\n".join(lines)


def curves(out: Path, kind: str) -> None:
    losses = []
    for log in CURVES:
        found = [(int(s), float(v)) for s, v in STEP.findall((out / "logs" / f"train_{log}.log").read_text())]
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
