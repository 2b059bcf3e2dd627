# Table 3.1 as the seed builds it: bagged regression trees on the seed's five features (L1, L2, theta,
# L3, FF) alone, on the same labels as ers_table_3_1.yaml (900 training scenes, the same 27 test
# scenes); 25 trees at leaf 20, the best of the leaf sizes measured for the five (RESULTS.md).
#   lerobot-lang bench table --config configs/eval/ers_table_3_1_seed_features.yaml --out outputs/ers_ring
# (each table's evaluation keeps its own table.md under --out; --out/table.md is the last table run there)
name: ers_table_3_1_seed_features
title: "ERS estimator vs brute force (seed 001 Table 3.1), the seed's five features"
ers:
  train_scenes: 900
  test_scenes: 27
  trees: 25
  leaf: 20
  workers: 2
  approach_frame: bearing
  retime_brute_force: 9   # the speed-up of one run: the brute force re-run on 9 test scenes after the estimator
paper: {ARE by obstacles 1-9: [0.0276, 0.0343, 0.0395, 0.0435, 0.0471, 0.0507, 0.0544, 0.0571, 0.0602], mean: 0.0458}
