# The second case seed of blobs27.yaml (issue 34: a default changes only on both): the same
# hearts, inputs and settings, other cases and noise; the paper's BO-VAE, the two candidates for the
# default and FS, the reference of the paired tests. Inputs: tools/study_inputs.sh --mixture-dims 5.
#   build/bin/cardiobo experiment configs/experiments/blobs27b.yaml -o out/blobs27b --device cuda
name: blobs27b
snr_db: 20
seed: 3412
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
  blobs: {per_heart: 9, min_fraction: 0.02, max_fraction: 0.40, compactness: 0.5, seed: 135}
methods:
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 105}
  - {name: bo-ei-post1-binary, kind: bo-vae, acquisition: ei-post1, budget: 105, theta_decoding: binary}
  - {name: bo-mix5-binary, kind: bo-vae, acquisition: ei-post1, budget: 210, vae: mix5, theta_decoding: binary}
  - {name: fs, kind: fs, budget: 1000}
