"""``lerobot-lang build sim``: scripted-expert demos of the tabletop as a LeRobot dataset."""

from __future__ import annotations

import argparse
from pathlib import Path

from dataset_builders import IMAGE_STORAGES
from lerobot_lang.cli.parsing import (
    SCALE_OUT_HELP,
    add_scale_out_arguments,
    parse_camera_size,
    scale_out_from,
)
from lerobot_lang.errors import InputError
from lerobot_lang.tasks import TASKS, parse_protocols

EXAMPLES = """\
protocols (repeat --protocol for several):
  clutter[=N]                 N real 3D distractors, 0..8 (bare: 2)
  disturbance[=move|push|knock]
                              the target is moved mid-episode; or (TFA) the cup is pushed away as the
                              gripper closes (push), or taken from the gripper once lifted (knock) (bare: move)
  illumination                random light colour and direction
  vocabulary=train|heldout    train words or LanguagePolicies' held-out test words
  interjection                the command changes to another target mid-episode
  visual_distractor           a textured box crosses the camera view once, touching nothing

examples:
  lerobot-lang build sim --task pick --episodes 200 --seed 0 --out data/tabletop_pick
  lerobot-lang build sim --task pour --episodes 100 --seed 1 --out data/pour_clutter \\
      --workers 2 --protocol clutter=3 --protocol illumination
  lerobot-lang build sim --task push --episodes 20 --seed 0 --out data/push --camera-size 96x128 --overwrite
  lerobot-lang build sim --task pick_pour --episodes 20000 --seed 0 --out data/pick_pour_lp --workers 2 \\
      --cameras none
  lerobot-lang build sim --task pick --episodes 100000 --seed 0 --out /shared/pick_100k --shards 200 \\
      --workers 64 --executor slurm --slurm-partition cpu --slurm-time 02:00:00

cameras: --cameras none records no camera at all (LanguagePolicies reads none): the dataset has no
observation.images.* feature and no videos; observation.state, action, observation.objects, the task
and its language rows are the same as a camera build's of the same seed (the detections are computed
on the --camera-size pixel grid either way). It renders nothing but the segmentation pass of the
detections the geometry cannot settle, and encodes no video: about twice as fast (2-core CPU).

DART: --expert-noise SIGMA records the states a slightly wrong policy would visit, each labelled with
the expert's correction (Laskey et al. 2017, "DART: noise injection for robust imitation learning"):
the env executes the expert's action plus Gaussian noise (SIGMA rad per arm joint; the gripper stays
clean), the frame's action is the expert's clean target from the state the noise led to, and the
expert replans its phase from the measured joints when they drift over 0.2 rad during a free-space
move. The noise level is recorded in build.json (expert_noise) and the dataset card; the expert's
success rate is printed as usual (only successful demos are kept; failed rollouts are re-drawn).
Expert success on 10 pick scenes (measured): 10/10 at 0.02 rad, 7/10 at 0.03, 5/10 at 0.05 (the
noisy arm bumps the cup), 0/10 at 0.1.

image storage: --image-storage png stores each camera frame as lerobot's own `image` feature (a
lossless PNG in the data parquet) instead of a video: the dataset is larger on disk, but a random
training sample decodes in a fraction of a millisecond instead of the ~6 ms of an AV1 seek, so image
policies are not starved by the decoder. lerobot's tools read both; `lerobot-edit-dataset
--operation.type convert_image_to_video` turns a PNG build into a video one later.

The dataset loads with LeRobotDataset(repo_id, root=OUT, video_backend="pyav") and trains with
lerobot-train --dataset.repo_id=REPO_ID --dataset.root=OUT --dataset.video_backend=pyav.

""" + SCALE_OUT_HELP


def add_parser(sources: argparse._SubParsersAction) -> None:
    parser = sources.add_parser(
        "sim",
        help="scripted-expert demos in the MuJoCo tabletop",
        description="Record successful scripted-expert demos of one tabletop task as a LeRobot dataset. "
        "Failed expert rollouts are re-drawn; the expert success rate is printed at the end.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--task", required=True, choices=TASKS, help="the task to demonstrate")
    parser.add_argument("--episodes", required=True, type=int, metavar="N", help="number of successful demos to keep")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="build seed: same seed, same demos (default 0)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="dataset directory to create")
    parser.add_argument(
        "--camera-size", type=parse_camera_size, default=(128, 128), metavar="HxW",
        help="image size, also the pixel grid of the detection boxes (default 128x128)",
    )
    parser.add_argument(
        "--cameras", type=parse_cameras, default=("top",), metavar="LIST",
        help="recorded cameras, comma-separated from top,front, or none (default top; see below)",
    )
    parser.add_argument(
        "--image-storage", choices=IMAGE_STORAGES, default="video",
        help="camera frames as video files (default; small) or as lerobot's PNG image feature (lossless, "
        "decodes several times faster for image-policy training; see below)",
    )
    parser.add_argument(
        "--expert-noise", type=float, default=0.0, metavar="SIGMA",
        help="DART demos: the expert's executed actions get N(0, SIGMA^2) rad of noise per arm joint, while "
        "the recorded actions stay its clean corrective ones (default 0: plain demos; see below)",
    )
    parser.add_argument(
        "--protocol", action="append", default=[], metavar="NAME[=VALUE]", help="perturbation protocol (see below)"
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing dataset at --out once the new one is complete"
    )
    parser.add_argument("--repo-id", metavar="ID", help="dataset repo id (default local/<name of --out>)")
    add_scale_out_arguments(parser)
    parser.set_defaults(run=run)


def parse_cameras(text: str) -> tuple[str, ...]:
    """``none`` -> ``()``, else the comma-separated camera names (``build_sim`` checks them)."""
    return () if text.strip().lower() == "none" else tuple(name.strip() for name in text.split(","))


def run(args: argparse.Namespace) -> int:
    from dataset_builders.sim import build_sim

    try:
        protocol = parse_protocols(args.protocol)
    except ValueError as error:
        raise InputError(error) from error
    report = build_sim(task=args.task, episodes=args.episodes, seed=args.seed, out=args.out, scale=scale_out_from(args),
                       camera_size=args.camera_size, protocol=protocol, overwrite=args.overwrite,
                       repo_id=args.repo_id, cameras=args.cameras, image_storage=args.image_storage,
                       expert_noise=args.expert_noise)
    print(report.summary())
    return 0
