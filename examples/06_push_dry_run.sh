#!/usr/bin/env bash
# Check a dataset and show what `lerobot-lang push` would upload to the Hugging Face hub (files and
# dataset card) without uploading anything.
#
#   bash examples/06_push_dry_run.sh DS me/NAME
set -euo pipefail

DS=${1:?usage: $0 DS OWNER/NAME}
REPO_ID=${2:?usage: $0 DS OWNER/NAME}

# Runs `lerobot-lang check` first and refuses a failing dataset.
lerobot-lang push --root "$DS" --repo-id "$REPO_ID" --dry-run

echo "to upload: drop --dry-run (token from HF_TOKEN or 'hf auth login'; --private, --revision BRANCH)"
echo "then: LeRobotDataset(\"$REPO_ID\", revision=\"v3.0\")"
