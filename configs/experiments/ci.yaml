# The CI study (docs/study.md): one small heart, two cases, every method at a small budget, a
# short simulation. Its inputs sit beside this file when it runs (the regression test copies it
# into a folder with small.h5 = `cardiobo prepare` of a 600-node heart and small_vae.h5 = a tiny
# VAE of it): paths are relative to the YAML's folder.
name: ci
snr_db: 20
seed: 7
batch: 1
reference: bo-ei-post1
simulation:
  time:
    duration_ms: 150
hearts:
  - name: small
    heart: small.h5
    vae: small_vae.h5
cases:
  list:
    - {id: small-lateral, heart: small, segments: [5, 6, 11, 12]}
  generate: {per_heart: 1, min_fraction: 0.05, max_fraction: 0.25, max_segments: 3, seed: 3}
methods:
  - {name: bo-ei, kind: bo-vae, acquisition: ei, budget: 20}
  - {name: bo-ei-iso, kind: bo-vae, acquisition: ei-iso, budget: 20}
  - {name: bo-ei-post1, kind: bo-vae, acquisition: ei-post1, budget: 20}
  - {name: bo-ei-postK, kind: bo-vae, acquisition: ei-postK, budget: 20}
  - {name: fs, kind: fs, budget: 50}
  - {name: fh, kind: fh, budget: 60, initial_partitions: 4, per_partition: 8, max_active: 4, min_partition_nodes: 20}
