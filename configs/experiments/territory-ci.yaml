# territory27's CPU-size twin (docs/study.md, "Territory cases"; docs/results.md): 8 coronary
# occlusions (the LAD, LCx and RCA in turn; transmural or subendocardial; a border zone of 8 mm,
# 1.2 node spacings, at θ = 0.3) on the CI heart, BO-VAE against FS and FH, 150 ms, on two CPU
# cores in about three minutes. Inputs beside this file, as configs/experiments/ci-heart8.yaml's
# header says: small.h5 = `geometry --nodes 600` + `prepare --set conductivity.calibrate=false`;
# small_vae_30k.h5 = `dataset small.h5 --samples 30000 --seed 2` + `train --epochs 30 --hidden 256
# --seed 3`.
# small_vae_mix_d5.h5 = `dataset small.h5 --samples 30000 --seed 2 --territory-fraction 0.25
# --segment-fraction 0.25` + `train --latent-dim 5 --epochs 30 --hidden 256 --seed 3` (issue 34's levers).
name: territory-ci
snr_db: 20
seed: 8
batch: 1
reference: bo-ei-post1
simulation:
  time:
    duration_ms: 150
hearts:
  - {name: small, heart: small.h5, vae: small_vae_30k.h5, vaes: [{name: mix5, file: small_vae_mix_d5.h5}]}
cases:
  territories: {per_heart: 8, min_position: 0.0, max_position: 0.6, transmural_fraction: 0.5,
                border_mm: 8, border_theta: 0.3, seed: 51}
methods:
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 105}
  # The second stage: 50 more evaluations refining θ per segment from the decoded best.
  - {name: bo-ei-post1-refine, kind: bo-vae, acquisition: ei-post1, budget: 105, refine: 50}
  # Issue 34's levers (docs/results.md): the binary decoding, and the d = 5 VAE of the mixed set.
  - {name: bo-binary, kind: bo-vae, acquisition: ei-post1, budget: 105, theta_decoding: binary}
  - {name: bo-mix5-binary, kind: bo-vae, acquisition: ei-post1, budget: 210, vae: mix5, theta_decoding: binary}
  - {name: fs, kind: fs, budget: 1000}
  - {name: fh, kind: fh, budget: 1000, initial_partitions: 8, per_partition: 15, max_active: 8}
