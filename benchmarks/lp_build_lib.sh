# Sourced by benchmarks/lp_datasize_run.sh and benchmarks/lp_40k_run.sh (needs BIN and EPISODES):
# build_pick_pour NAME SEED [NOTE] builds data/NAME, a camera-less pick_pour set of $EPISODES scenes with
# 2 workers, unless it exists, and appends its wall time to logs/build_datasize.log.
build_pick_pour() {
  [ -d data/$1 ] && return
  local start; start=$(date +%s)
  $BIN/lerobot-lang build sim --task pick_pour --episodes "$EPISODES" --seed "$2" --out data/$1 --repo-id local/$1 \
    --workers 2 --cameras none > logs/build_$1.log 2>&1
  echo "build $1: $EPISODES scenes (seed $2) in $(( $(date +%s) - start )) s (--cameras none, 2 workers${3:+, $3})" | tee -a logs/build_datasize.log
}
