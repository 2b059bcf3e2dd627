"""``lerobot-lang detect``: LanguagePolicies' detector, trained on sim renders (:mod:`lerobot_lang.detect`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from lerobot_lang.cli.parsing import parse_camera_size, require_at_least
from lerobot_lang.errors import InputError

DESCRIPTION = """LanguagePolicies' detector (issue 18): a small heat-map detector (CenterNet-style) that
writes LP's 6x5 detection rows [class_id, ymin, xmin, ymax, xmax] from one camera frame.

  train  on any LeRobot dataset with a camera and observation.objects (every `build sim` dataset:
         the oracle's rows are the labels); writes MODEL/model.safetensors and MODEL/config.json
  eval   on unseen lang_tabletop scenes (eval seeds 100000..) under bench protocols: accuracy as
         LP's seed counts it (class right and IoU >= 0.5), per-class precision / recall / AP and
         mAP@0.5, and the latency per frame on one core; writes OUT/report.{json,md}
  annotate  a copy of any LeRobot dataset with a camera, with the detector's rows as
         observation.objects (lerobot's modify_features; checked, then renamed into place), so LP and
         FCVN-attention train on a camera-only dataset"""
EXAMPLES = """examples:
  lerobot-lang build sim --task pick --episodes 1000 --seed 0 --out data/pick_128 --camera-size 128x128 --workers 2
  lerobot-lang detect train --root data/pick_128 --out outputs/detector --minutes 30 --frame-stride 8
  lerobot-lang detect train --root data/my_set --out outputs/detector_mine --minutes 10 --lr 1e-3 --init outputs/detector
  lerobot-lang detect eval --model outputs/detector --out outputs/detector/eval --scenes 1000 --protocols benign,illumination
  lerobot-lang detect annotate --root data/my_camera_set --model outputs/detector --out data/my_camera_set_rows
"""


def add_parser(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("detect", help="LanguagePolicies' detector: train it on sim renders, score it",
                                 description=DESCRIPTION, epilog=EXAMPLES,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    steps = parser.add_subparsers(dest="step", required=True, metavar="STEP")
    train = steps.add_parser("train", help="train the detector on a dataset's frames and detection rows",
                             description="Train the heat-map detector on a LeRobot dataset with a camera and "
                             "observation.objects.", epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    train.add_argument("--root", type=Path, required=True, help="the dataset (camera + observation.objects)")
    train.add_argument("--out", type=Path, required=True, help="the detector folder to write (replaced atomically)")
    train.add_argument("--steps", type=int, default=3000, help="optimizer steps (default 3000)")
    train.add_argument("--minutes", type=float, default=None, help="stop and save after this much wall time")
    train.add_argument("--batch-size", type=int, default=32, help="frames a step (default 32)")
    train.add_argument("--lr", type=float, default=2e-3,
                       help="Adam learning rate, cosine-decayed over --steps or --minutes, whichever ends first (default 2e-3)")
    train.add_argument("--frame-stride", type=int, default=4,
                       help="train on every k-th frame of each episode (default 4); more scenes beat more frames "
                       "of the same scenes: 1,000 scenes at 8 gave 0.988 where 300 at 4 gave 0.960 (RESULTS.md)")
    train.add_argument("--image-size", type=parse_camera_size, default=None, metavar="HxW",
                       help="the network's input size (default: the dataset's camera size)")
    train.add_argument("--camera-key", default="observation.images.top", help="the camera the rows describe")
    train.add_argument("--init", type=Path, default=None, metavar="MODEL",
                       help="start from this detector's weights and config (continue a run, or adapt a detector "
                       "to your own dataset); --image-size is then the detector's")
    train.add_argument("--seed", type=int, default=0, help="batches and augmentations (default 0)")
    train.set_defaults(run=run_train)
    evaluate = steps.add_parser("eval", help="score a detector on unseen sim scenes", epilog=EXAMPLES,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    evaluate.add_argument("--model", type=Path, required=True, help="a folder written by detect train")
    evaluate.add_argument("--out", type=Path, required=True, help="where report.json and report.md go")
    evaluate.add_argument("--scenes", type=int, default=1000, help="unseen scenes per protocol (default 1000)")
    evaluate.add_argument("--protocols", default="benign,illumination",
                          help="comma-separated bench protocols (default benign,illumination)")
    evaluate.add_argument("--camera-size", type=parse_camera_size, default=None, metavar="HxW",
                          help="the env camera (default: the detector's input size)")
    evaluate.set_defaults(run=run_eval)
    annotate = steps.add_parser("annotate", help="copy a dataset with the detector's rows as observation.objects",
                                epilog=EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    annotate.add_argument("--root", type=Path, required=True, help="any LeRobot dataset with a camera")
    annotate.add_argument("--model", type=Path, required=True, help="a folder written by detect train")
    annotate.add_argument("--out", type=Path, required=True, help="the annotated copy to write")
    annotate.add_argument("--camera-key", default="observation.images.top", help="the camera to detect in")
    annotate.add_argument("--replace", action="store_true",
                          help="the dataset has observation.objects already (e.g. the sim's oracle): replace it")
    annotate.add_argument("--overwrite", action="store_true", help="replace --out if it is a dataset")
    annotate.set_defaults(run=run_annotate)


def run_train(args: argparse.Namespace) -> int:
    require_at_least(args, steps=1, batch_size=1, frame_stride=1)
    if args.minutes is not None and args.minutes <= 0:
        raise InputError("--minutes must be positive")
    if not (args.root / "meta" / "info.json").is_file():
        raise InputError(f"{args.root}: not a LeRobot dataset (no meta/info.json)")
    from lerobot_lang.detect.model import DetectorConfig
    from lerobot_lang.detect.training import TrainingSettings, train_detector

    settings = TrainingSettings(steps=args.steps, minutes=args.minutes, batch_size=args.batch_size, lr=args.lr,
                                frame_stride=args.frame_stride, seed=args.seed, camera_key=args.camera_key)
    if args.init is not None and args.image_size:
        raise InputError("--init MODEL fixes the input size; drop --image-size")
    config = DetectorConfig(image_size=args.image_size) if args.image_size else None
    summary = train_detector(args.root, args.out, settings, config, init=args.init)
    print(f"trained {summary['steps']} steps on {summary['frames']} frames in {summary['seconds']} s "
          f"({summary['samples_per_s']} frames/s), loss {summary['final_loss']:.3f} -> {args.out.resolve()}")
    return 0


def run_eval(args: argparse.Namespace) -> int:
    from lerobot_lang.tasks import BENCH_PROTOCOLS

    require_at_least(args, scenes=1)
    protocols = [p.strip() for p in args.protocols.split(",") if p.strip()]
    unknown = sorted(set(protocols) - set(BENCH_PROTOCOLS))
    if unknown or not protocols:
        raise InputError(f"unknown protocol(s) {unknown or protocols}; choose from {', '.join(BENCH_PROTOCOLS)}")
    from lerobot_lang.detect.evaluation import latency_ms, scene_frames, score_detector
    from lerobot_lang.detect.model import load_detector

    model = load_detector(args.model)
    camera = tuple(args.camera_size or model.config.image_size)
    report = {"model": str(args.model), "camera_size": list(camera), "protocols": {}}
    for protocol in protocols:
        frames, rows = scene_frames(args.scenes, protocol, camera)
        report["protocols"][protocol] = score_detector(model, frames, rows)
    report["latency_ms"] = latency_ms(model, frames[0])
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "report.json").write_text(json.dumps(report, indent=1))
    lines = [f"detector `{args.model}`, {args.scenes} unseen scenes per protocol, camera {camera[0]}x{camera[1]}, "
             f"{report['latency_ms']:.1f} ms a frame (one core)", "",
             "| protocol | objects | accuracy (class + IoU >= 0.5) | mAP@0.5 |", "|---|---:|---:|---:|"]
    for protocol, r in report["protocols"].items():
        lines.append(f"| {protocol} | {r['objects']} | {r['accuracy']:.3f} | {r['mAP50']:.3f} |")
        print(f"{protocol:>12}: accuracy {r['accuracy']:.3f}  mAP@0.5 {r['mAP50']:.3f}  ({r['objects']} objects)")
    (args.out / "report.md").write_text("\n".join(lines) + "\n")
    print(f"latency {report['latency_ms']:.1f} ms a frame; report: {(args.out / 'report.md').resolve()}")
    return 0


def run_annotate(args: argparse.Namespace) -> int:
    from lerobot_lang.detect.annotate import annotate

    out = annotate(args.root, args.model, args.out, args.camera_key, args.replace, args.overwrite)
    print(f"annotated {args.root} with {args.model}'s rows -> {out}")
    return 0
