# The ease-of-reach estimator against the brute force (seed 001, chapter 3, Table 3.1): brute-force
# labels for 300 training scenes (seeds 0..; the paper's 100 gave ARE 0.0627 here, 300 give 0.0618)
# and 27 test scenes (seeds 100000.., 3 per obstacle count 1-9), bagged regression trees on the seed's five features, ARE per obstacle count and the speed-up.
#   lerobot-lang bench table --config configs/eval/ers_table_3_1.yaml     # ~35 min on 2 cores
# Goal (issue 16): mean ARE <= 0.04 over 1-9 obstacles (paper 0.046), estimator >= 1000 x faster than the brute force.
name: ers_table_3_1
title: "ERS estimator vs brute force (seed 001 Table 3.1)"
ers:
  train_scenes: 300
  test_scenes: 27
  trees: 25         # the same ARE as 50 or 200 trees at leaf 20 (RESULTS.md), half the walk of 50
  leaf: 20
  workers: 2
  approach_frame: bearing
paper: {ARE by obstacles 1-9: [0.0276, 0.0343, 0.0395, 0.0435, 0.0471, 0.0507, 0.0544, 0.0571, 0.0602], mean: 0.0458}
