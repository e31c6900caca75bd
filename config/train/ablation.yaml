# zenav train ablation (zenav/train/highlevel.py: AblationConfig): the paper's high-level
# ablations, plain DDQN + HER without demonstrations, same budget and seed each.
runs:
  - {label: "A* reward, LOMap", config: config/train/ablation/astar.yaml}
  - {label: "Euclidean reward, LOMap", config: config/train/ablation/euclid.yaml}
  - {label: "sparse reward, LOMap", config: config/train/ablation/sparse.yaml}
  - {label: "A* reward, raw lidar", config: config/train/ablation/lidar.yaml}
figure: docs/figures/highlevel_ablation.png
summary: docs/figures/highlevel_ablation.json
