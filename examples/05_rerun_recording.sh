#!/usr/bin/env bash
# Write one episode of a LeRobot dataset as a rerun recording (.rrd): cameras, state and action on
# lerobot-dataset-viz's timelines, plus detection boxes, the sentence, subtasks and interjections.
#
#   bash examples/05_rerun_recording.sh DS [RRD]        # default RRD: outputs/examples/<DS name>_episode_<EPISODE>.rrd
#   EPISODE=3 OPEN=1 bash examples/05_rerun_recording.sh data/tabletop_pick
set -euo pipefail

DS=${1:?usage: $0 DS [RRD]}
EPISODE=${EPISODE:-0}
RRD=${2:-outputs/examples/$(basename "$DS")_episode_$EPISODE.rrd}
OPEN=${OPEN:-0}          # 1: open the viewer afterwards (needs a display)

mkdir -p "$(dirname "$RRD")"
# Add --policy CKPT to replay a LanguagePolicies checkpoint beside the demo (attention, predictions).
lerobot-lang viz --root "$DS" --episode "$EPISODE" --out "$RRD"

echo "open it with:  rerun $RRD"
if [[ $OPEN == 1 ]]; then
  rerun "$RRD"
fi
