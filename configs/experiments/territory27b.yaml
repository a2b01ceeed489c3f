# The second case seed of territory27.yaml (issue 34: a default changes only on both): the same
# hearts, inputs and settings, other cases and noise; the paper's BO-VAE, the two candidates for the
# default and FS, the reference of the paired tests. Inputs: tools/study_inputs.sh --mixture-dims 5.
#   build/bin/cardiobo experiment configs/experiments/territory27b.yaml -o out/territory27b --device cuda
name: territory27b
snr_db: 20
seed: 3411
batch: 1
reference: fs
hearts:
  - {name: patient1, heart: ../../out/patient1/heart.h5, vae: ../../out/patient1/vae.h5, measure_on: ../../out/patient1/heart_fine.h5,
     vaes: [{name: mix5, file: ../../out/patient1/vae_mix_d5.h5}]}
  - {name: patient2, heart: ../../out/patient2/heart.h5, vae: ../../out/patient2/vae.h5, measure_on: ../../out/patient2/heart_fine.h5,
     vaes: [{name: mix5, file: ../../out/patient2/vae_mix_d5.h5}]}
  - {name: patient3, heart: ../../out/patient3/heart.h5, vae: ../../out/patient3/vae.h5, measure_on: ../../out/patient3/heart_fine.h5,
     vaes: [{name: mix5, file: ../../out/patient3/vae_mix_d5.h5}]}
cases:
  territories: {per_heart: 9, min_position: 0.0, max_position: 0.6, transmural_fraction: 0.5,
                border_mm: 6, border_theta: 0.3, seed: 134}
methods:
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 105}
  - {name: bo-ei-post1-binary, kind: bo-vae, acquisition: ei-post1, budget: 105, theta_decoding: binary}
  - {name: bo-mix5-binary, kind: bo-vae, acquisition: ei-post1, budget: 210, vae: mix5, theta_decoding: binary}
  - {name: fs, kind: fs, budget: 1000}
