# A first comparison on the CI heart (docs/results.md, "Study on the CI heart"): 8 generated
# infarcts, BO-VAE (ei, ei-post1) against FS and FH, 150 ms, on two CPU cores in ~4 minutes.
# Inputs beside this file: small.h5 = `geometry --nodes 600` + `prepare --set
# conductivity.calibrate=false`; small_vae_30k.h5 = `dataset small.h5 --samples 30000 --seed 2`
# + `train --epochs 30 --hidden 256 --seed 3` (the VAE of docs/results.md).
# small_vae_mix_d5.h5 = `dataset small.h5 --samples 30000 --seed 2 --territory-fraction 0.25
# --segment-fraction 0.25` + `train --latent-dim 5 --epochs 30 --hidden 256 --seed 3` (issue 34's levers).
name: ci-heart-8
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
  generate: {per_heart: 8, min_fraction: 0.02, max_fraction: 0.40, max_segments: 6, seed: 8}
methods:
  - {name: bo-ei, kind: bo-vae, acquisition: ei, budget: 105}
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 105}
  # The second stage: 50 more evaluations refining θ per segment from the decoded best.
  - {name: bo-ei-refine, kind: bo-vae, acquisition: ei, budget: 105, refine: 50}
  - {name: bo-ei-post1-refine, kind: bo-vae, acquisition: ei-post1, budget: 105, refine: 50}
  # The GP fit: 20-start refits after every observation; a noise floor of 1e-3.
  - {name: bo-ei-post1-gpfull, kind: bo-vae, acquisition: ei-post1, budget: 105, gp_refit_every: 1, gp_random_starts: 20}
  - {name: bo-ei-post1-gpnoise, kind: bo-vae, acquisition: ei-post1, budget: 105, gp_noise_min: 1e-3}
  # The composite objective: a GP per principal component of the ECGs (plain EI).
  - {name: bo-composite, kind: bo-vae, model: composite, budget: 105}
  # Issue 34's levers (docs/results.md): the binary decoding, and the d = 5 VAE of the mixed set.
  - {name: bo-binary, kind: bo-vae, acquisition: ei-post1, budget: 105, theta_decoding: binary}
  - {name: bo-mix5-binary, kind: bo-vae, acquisition: ei-post1, budget: 210, vae: mix5, theta_decoding: binary}
  - {name: fs, kind: fs, budget: 1000}
  - {name: fh, kind: fh, budget: 1000, initial_partitions: 8, per_partition: 15, max_active: 8}
