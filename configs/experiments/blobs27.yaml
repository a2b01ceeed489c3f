# Issue 34's blob study (docs/study.md, "Blob cases"): 27 region-grown infarcts, 9 on each patient
# heart, 2–40 % of the nodes as the VAE's masks, from the study's own seed; each measured ECG
# simulated on the patient's fine twin (no inverse crime), 450 ms, 20 dB. Its CPU-size twin:
# blobs-ci.yaml. Inputs: tools/study_inputs.sh --mixture-dims 5 (out/patient{1,2,3}/); paths relative to this file.
#   build/bin/cardiobo experiment configs/experiments/blobs27.yaml -o out/blobs27 --device cuda
name: blobs27
snr_db: 20
seed: 3402
batch: 1
reference: bo-ei-post1
hearts:
  - {name: patient1, heart: ../../out/patient1/heart.h5, vae: ../../out/patient1/vae.h5, measure_on: ../../out/patient1/heart_fine.h5,
     vaes: [{name: d5, file: ../../out/patient1/vae_d5.h5}, {name: mix5, file: ../../out/patient1/vae_mix_d5.h5}]}
  - {name: patient2, heart: ../../out/patient2/heart.h5, vae: ../../out/patient2/vae.h5, measure_on: ../../out/patient2/heart_fine.h5,
     vaes: [{name: d5, file: ../../out/patient2/vae_d5.h5}, {name: mix5, file: ../../out/patient2/vae_mix_d5.h5}]}
  - {name: patient3, heart: ../../out/patient3/heart.h5, vae: ../../out/patient3/vae.h5, measure_on: ../../out/patient3/heart_fine.h5,
     vaes: [{name: d5, file: ../../out/patient3/vae_d5.h5}, {name: mix5, file: ../../out/patient3/vae_mix_d5.h5}]}
cases:
  blobs: {per_heart: 9, min_fraction: 0.02, max_fraction: 0.40, compactness: 0.5, seed: 35}
methods:
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 105}
  - {name: bo-ei-post1-refine, kind: bo-vae, acquisition: ei-post1, budget: 105, refine: 50}
  # d = 5: twice the paper's budget, for the larger space.
  - {name: bo-ei-post1-d5, kind: bo-vae, acquisition: ei-post1, budget: 210, vae: d5}
  # Issue 34's levers: the binary decoding, and the d = 5 VAE of the mixed training set (a quarter
  # territories, a quarter segment unions; tools/study_inputs.sh --mixture-dims 5).
  - {name: bo-ei-post1-binary, kind: bo-vae, acquisition: ei-post1, budget: 105, theta_decoding: binary}
  - {name: bo-mix5-binary, kind: bo-vae, acquisition: ei-post1, budget: 210, vae: mix5, theta_decoding: binary}
  - {name: fs, kind: fs, budget: 1000}
  - {name: fh, kind: fh, budget: 2000, initial_partitions: 8, per_partition: 15, max_active: 8}
