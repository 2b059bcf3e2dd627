# The ease-of-reach estimator against the brute force (seed 001, chapter 3, Table 3.1): brute-force
# labels for 900 training scenes (seeds 0..) and 27 test scenes (seeds 100000.., 3 per obstacle
# count 1-9), bagged regression trees, ARE per obstacle count and the speed-up. The trees learn and
# estimate only the 296 grid points where some training scene has ERS > 0 (0 elsewhere, exactly).
# The trees read the seed's five features and the scene map (ours: 96 features of where the clutter
# stands round the cup and the base, in the frame of the base's line to the cup; `ers train
# --scene-map`). The seed's five alone, on the same labels: ers_table_3_1_seed_features.yaml
# (give both the same --out to label the scenes once).
#   lerobot-lang bench table --config configs/eval/ers_table_3_1.yaml --out outputs/ers_ring   # ~50 min on 2 cores (labels)
# Goal (issue 16): mean ARE <= 0.04 over 1-9 obstacles (paper 0.046), estimator >= 1000 x faster than the brute force.
name: ers_table_3_1
title: "ERS estimator vs brute force (seed 001 Table 3.1), the seed's five features + the scene map"
ers:
  train_scenes: 900   # RESULTS.md, issue 16: with the map, 600 / 900 scenes: ARE 0.0404 / 0.0384 (leaf 5, 25 trees)
  test_scenes: 27
  trees: 15          # 25 trees: ARE -0.0003 at ~1.7 x the trees' time (RESULTS.md)
  leaf: 10            # 25 trees: 0.0388 (leaf 5: 0.0384, 20: 0.0400), shallower trees than leaf 5's (RESULTS.md)
  workers: 2
  approach_frame: bearing
  retime_brute_force: 9   # the speed-up of one run: the brute force re-run on 9 test scenes after the estimator
  scene_map: true
paper: {ARE by obstacles 1-9: [0.0276, 0.0343, 0.0395, 0.0435, 0.0471, 0.0507, 0.0544, 0.0571, 0.0602], mean: 0.0458}
