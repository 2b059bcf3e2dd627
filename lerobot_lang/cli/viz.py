"""``lerobot-lang viz``: one episode of a dataset as a rerun ``.rrd`` (optionally with a policy's replay)."""

from __future__ import annotations

import argparse
import os
import shutil
from pathlib import Path

from lerobot_lang.cli.parsing import require_checkpoint

EXAMPLES = """\
examples:
  lerobot-lang viz --root data/pick_pour --episode 3     # -> data/local_pick_pour_episode_3.rrd
  lerobot-lang viz --root data/pick_pour --out outputs/rrd --compress-images
  lerobot-lang viz --root data/pick_pour --episode 3 --policy CKPT --out outputs/ep3_lp.rrd
  rerun data/local_pick_pour_episode_3.rrd               # open it in the rerun viewer

The .rrd has what lerobot-dataset-viz logs (the cameras, state, action on the frame_index and
timestamp timelines) plus the detection boxes (observation.images.top/detections), the sentence,
subtask rows and interjections (language/*), the paraphrases and the task spec.
"""


def add_parser(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "viz",
        help="write one episode of a dataset as a rerun .rrd file",
        description="Write one episode of a LeRobot dataset as a rerun .rrd (lerobot-dataset-viz's view plus\n"
        "detections and language) and print the file's path.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--root", required=True, type=Path, metavar="DS", help="the dataset directory")
    parser.add_argument("--episode", type=int, default=0, metavar="I", help="episode index (default 0)")
    parser.add_argument(
        "--out", type=Path, metavar="DIR|F.rrd",
        help="the .rrd file to write (a name ending in .rrd), or a folder for it (default: the folder that holds DS)"
    )
    parser.add_argument(
        "--repo-id", metavar="ID", help="dataset repo id (default: the build's, else local/<name of DS>)"
    )
    parser.add_argument("--compress-images", action="store_true", help="log JPEG frames: smaller file, lossy images")
    parser.add_argument("--policy", type=Path, metavar="CKPT",
                        help="a pretrained_model folder: replay it on the episode and log its predicted joints,\n"
                        "attention over the detection boxes and phase beside the recording")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_lang import sidecar
    from lerobot_lang.viz.rerun_episode import check_episode, record_episode

    check_episode(args.root, args.episode)
    extra = {}
    if args.policy is not None:
        require_checkpoint(args.policy)
        from lerobot_lang.viz.policy_replay import replay_policy

        replay = replay_policy(args.policy, args.root, args.episode, args.repo_id or sidecar.repo_id(args.root))
        extra = {"predicted_actions": replay.actions, "attention": replay.attention, "phase": replay.phase}
    to_file = args.out is not None and args.out.suffix == ".rrd"
    out_dir = args.out.parent / f".{args.out.name}.partial-{os.getpid()}" if to_file else args.out
    try:
        rrd = record_episode(args.root, args.episode, out_dir=out_dir, repo_id=args.repo_id,
                             compress_images=args.compress_images, **extra)
        if to_file:
            os.replace(rrd, args.out)
            rrd = args.out
    finally:
        if to_file:
            shutil.rmtree(out_dir, ignore_errors=True)
    print(rrd.resolve())
    return 0
