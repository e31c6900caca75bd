# zenav report (zenav/eval/report.py: ReportConfig): the paper's simulation tables on our scenes.
episodes: 100                 # per cell (the paper's count)
static_scenarios: [office1, office2, home1, home2, office_maze, 'procedural:4000000']
                              # beyond the paper: office_maze, and 100 generated maps no training or
                              # selection ever used (one per episode: seeds 4000000 + i)
static_policies: [ppo, cpo, hrl, dwa, oracle-cpo]   # zenav eval --policy presets
static_seed: 1000             # episode i uses seed static_seed + i
static_lidar_noise: 0.01      # [m] range noise on the static scenes: without it a fixed-start task
                              # is one trajectory repeated (docs/results.md); null: the sim's (none)
static_safety: [hrl]          # also run with the safety filter, as the default graph runs them
dynamic_scenario: site30
dynamic_peds: [0, 5, 10, 15]
dynamic_policies: [cpo, ppo, dwa]
dynamic_seed: 2000
dynamic_safety: [cpo]         # also run with the safety filter (the paper's rows: the policies alone)
restaurant_scenario: restaurant
restaurant_speeds: [0.5, 0.8, 1.2]   # [m/s] pedestrians' desired speed
restaurant_policy: hrl        # with and without the safety filter
restaurant_seed: 3000
alone_watchdog: false         # the learned low level's progress watchdog in the rows without the filter:
                              # off, the paper's system (the learned policies alone)
safety_watchdog: true         # ... and in the rows with it: on, the filter and the watchdog (null: as
                              # config/lowlevel.yaml has it, the default graph's; false: the filter over
                              # the paper's system)
records: runs/report          # per-cell JSON lines: an interrupted report resumes
figures: docs/figures
results: docs/results.md      # the region between <!-- report --> markers is rewritten
paper_episodes: 100           # the paper's episodes a scene (its tables), for the comparison with it ...
paper_alpha: 0.05             # ... where a rate short of the paper's by more than chance at this level is "short"
claims:                       # the paper's qualitative claims, each tested on two cells' paired episodes
  - {claim: "HRL escapes the local minimum where the low level alone is trapped", better: home2 hrl, than: home2 cpo, metric: SR}
  - {claim: "CPO collides less than PPO", better: site30 peds=15 cpo, than: site30 peds=15 ppo, metric: CT}
  - {claim: "the safety filter cuts collisions at high pedestrian speed", better: restaurant v=1.2 hrl +safety, than: restaurant v=1.2 hrl, metric: CT}
