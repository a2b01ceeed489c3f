# The accuracy levers' ablation on the paper's 27 cases (docs/results.md): BO-VAE ei-post1 as the paper runs
# it against each lever alone — the GP fit refitted from 20 starts after every observation, a noise
# floor, the refinement stage past the decoder, the composite objective — and FS as the bar to clear. Same cases, noise and
# inputs as synthetic27.yaml (tools/study_inputs.sh); run it again with `seed: 2019` and another
# `cases.generate.seed` before a lever becomes the default (two case seeds).
#   build/bin/cardiobo experiment configs/experiments/ablation27.yaml -o out/ablation27 --device cuda
name: ablation27
snr_db: 20
seed: 2018
batch: 1
reference: bo-ei-post1
hearts:
  - {name: patient1, heart: ../../out/patient1/heart.h5, vae: ../../out/patient1/vae.h5}
  - {name: patient2, heart: ../../out/patient2/heart.h5, vae: ../../out/patient2/vae.h5}
  - {name: patient3, heart: ../../out/patient3/heart.h5, vae: ../../out/patient3/vae.h5}
cases:
  generate: {per_heart: 9, min_fraction: 0.02, max_fraction: 0.40, max_segments: 8, seed: 27}
methods:
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 105}
  - {name: bo-ei-post1-gpfull, kind: bo-vae, acquisition: ei-post1, budget: 105, gp_refit_every: 1, gp_random_starts: 20}
  - {name: bo-ei-post1-gpnoise, kind: bo-vae, acquisition: ei-post1, budget: 105, gp_noise_min: 1e-3}
  - {name: bo-ei-post1-refine, kind: bo-vae, acquisition: ei-post1, budget: 105, refine: 50}
  - {name: bo-composite, kind: bo-vae, model: composite, budget: 105}
  - {name: bo-ei-post1-all, kind: bo-vae, acquisition: ei-post1, budget: 105, refine: 50, gp_refit_every: 1,
     gp_random_starts: 20, gp_noise_min: 1e-3}
  - {name: fs, kind: fs, budget: 1000}
