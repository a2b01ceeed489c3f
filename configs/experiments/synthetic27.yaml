# The paper's synthetic study (docs/study.md): 27 infarcts made of AHA segments, 2–40 % of the
# nodes, 9 on each of the three patients, 120 leads at 20 dB; BO-VAE with the four acquisitions
# (d = 2, the paper's VAE trained per heart) and with ei-post1 at d = 5, against FS and FH; and
# issue 34's candidates for the default (the binary decoding; the d = 5 VAE of the mixed set), whose
# median Dice must stay within 0.05 of FS's on these segment cases.
# Inputs: tools/study_inputs.sh --mixture-dims 5 (out/patient{1,2,3}/); paths are relative to this file.
#   build/bin/cardiobo experiment configs/experiments/synthetic27.yaml -o out/synthetic27 --device cuda
name: synthetic27
snr_db: 20
seed: 2018
batch: 1                 # q = 1, as the paper
reference: bo-ei-post1
hearts:
  - {name: patient1, heart: ../../out/patient1/heart.h5, vae: ../../out/patient1/vae.h5,
     vaes: [{name: d5, file: ../../out/patient1/vae_d5.h5}, {name: mix5, file: ../../out/patient1/vae_mix_d5.h5}]}
  - {name: patient2, heart: ../../out/patient2/heart.h5, vae: ../../out/patient2/vae.h5,
     vaes: [{name: d5, file: ../../out/patient2/vae_d5.h5}, {name: mix5, file: ../../out/patient2/vae_mix_d5.h5}]}
  - {name: patient3, heart: ../../out/patient3/heart.h5, vae: ../../out/patient3/vae.h5,
     vaes: [{name: d5, file: ../../out/patient3/vae_d5.h5}, {name: mix5, file: ../../out/patient3/vae_mix_d5.h5}]}
cases:
  generate: {per_heart: 9, min_fraction: 0.02, max_fraction: 0.40, max_segments: 8, seed: 27}
methods:
  - {name: bo-ei, kind: bo-vae, acquisition: ei, budget: 105}
  - {name: bo-ei-iso, kind: bo-vae, acquisition: ei-iso, budget: 105}
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 105}
  - {name: bo-ei-postK, kind: bo-vae, acquisition: ei-postK, budget: 105}
  # d = 5: 10 initial points and twice the paper's budget, for the larger space.
  - {name: bo-ei-post1-d5, kind: bo-vae, acquisition: ei-post1, budget: 210, vae: d5}
  # Issue 34's levers, as in territory27.yaml and blobs27.yaml.
  - {name: bo-ei-post1-binary, kind: bo-vae, acquisition: ei-post1, budget: 105, theta_decoding: binary}
  - {name: bo-mix5-binary, kind: bo-vae, acquisition: ei-post1, budget: 210, vae: mix5, theta_decoding: binary}
  # FS: the paper's FS took ~850 evaluations (BO-VAE's 105 were 12 % of them); budget 1 000.
  - {name: fs, kind: fs, budget: 1000}
  # FH: the paper's took ~8 000 (BO-VAE's were 1.3 %); budget 2 000 here, stated in the results.
  - {name: fh, kind: fh, budget: 2000, initial_partitions: 8, per_partition: 15, max_active: 8}
