"""Training and validation MSE curves of lerobot-train runs (as Deb's Figures 9-12), one PNG.

    .venv/bin/python benchmarks/mse_curves.py --val-root data/pick50_val --out benchmarks/figures/fcvn_mse_curves.png \
        --run "FCVN attention=outputs/r6/fcvn_attention:logs/train_fcvn_attention.log" \
        --run "FCVN language=outputs/r6/fcvn_language:logs/train_fcvn_language.log" --log-freq 25 --stride 4

Training MSE: the ``mse_loss`` of lerobot-train's log lines (the mean over the last ``log_freq``
steps; line i is step (i+1)·log_freq). Validation MSE: every saved checkpoint of the run scored on
every ``stride``-th frame of the held-out dataset by ``fcvn_val_loss.held_out_losses``. The numbers
are also written next to the PNG as JSON. MSE is in lerobot's normalised [-1, 1] action units.
"""

import argparse
import json
import re
from pathlib import Path

import torch
from fcvn_val_loss import held_out_losses

LOSS = re.compile(r"ot_train\.py:\d+ step:\S+ .*?\bmse_loss:([0-9.eE+-]+)")


def training_curve(log: Path, log_freq: int) -> tuple[list[int], list[float]]:
    values = [float(m.group(1)) for m in LOSS.finditer(log.read_text(errors="replace"))]
    return [(i + 1) * log_freq for i in range(len(values))], values


def validation_curve(run: Path, root: str, stride: int, key: str) -> tuple[list[int], list[float]]:
    steps, values = [], []
    for ckpt in sorted((run / "checkpoints").glob("[0-9]*/pretrained_model")):
        steps.append(int(ckpt.parent.name))
        values.append(held_out_losses(str(ckpt), root, stride)[key])
        print(f"{run.name} step {steps[-1]}: val {key} {values[-1]:.4f}", flush=True)
    return steps, values


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--val-root", required=True)
    parser.add_argument("--out", required=True, type=Path)
    parser.add_argument("--run", action="append", required=True, metavar="LABEL=OUTPUT_DIR:LOG")
    parser.add_argument("--log-freq", type=int, required=True, help="the runs' --log_freq")
    parser.add_argument("--stride", type=int, default=1, help="score every K-th validation frame")
    parser.add_argument("--key", default="mse_loss", help="the forward() info key to plot")
    args = parser.parse_args()
    torch.set_num_threads(1)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = {}
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for i, spec in enumerate(args.run):
        label, paths = spec.split("=", 1)
        run, log = paths.rsplit(":", 1)
        train = training_curve(Path(log), args.log_freq)
        val = validation_curve(Path(run), args.val_root, args.stride, args.key)
        curves[label] = {"train": dict(zip(("steps", "values"), train, strict=True)),
                         "validation": dict(zip(("steps", "values"), val, strict=True))}
        ax.plot(*train, color=f"C{i}", alpha=0.6, label=f"{label}: training")
        ax.plot(*val, "o-", color=f"C{i}", label=f"{label}: validation")
    ax.set_xlabel("lerobot-train step")
    ax.set_ylabel(f"{args.key} (normalised actions)")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=120)
    args.out.with_suffix(".json").write_text(json.dumps(curves, indent=1))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
