# territory27's CPU-size twin (docs/study.md, "Territory cases"; docs/results.md): 8 coronary
# occlusions (the LAD, LCx and RCA in turn; transmural or subendocardial; a border zone of 8 mm,
# 1.2 node spacings, at θ = 0.3) on the CI heart, BO-VAE against FS and FH, 150 ms, on two CPU
# cores in under two minutes. Inputs beside this file, as configs/experiments/ci-heart8.yaml's
# header says: small.h5 = `geometry --nodes 600` + `prepare --set conductivity.calibrate=false`;
# small_vae_30k.h5 = `dataset small.h5 --samples 30000 --seed 2` + `train --epochs 30 --hidden 256
# --seed 3`.
name: territory-ci
snr_db: 20
seed: 8
batch: 1
reference: bo-ei-post1
simulation:
  time:
    duration_ms: 150
hearts:
  - {name: small, heart: small.h5, vae: small_vae_30k.h5}
cases:
  territories: {per_heart: 8, min_position: 0.0, max_position: 0.6, transmural_fraction: 0.5,
                border_mm: 8, border_theta: 0.3, seed: 51}
methods:
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 105}
  # The second stage: 50 more evaluations refining θ per segment from the decoded best.
  - {name: bo-ei-post1-refine, kind: bo-vae, acquisition: ei-post1, budget: 105, refine: 50}
  - {name: fs, kind: fs, budget: 1000}
  - {name: fh, kind: fh, budget: 1000, initial_partitions: 8, per_partition: 15, max_active: 8}
