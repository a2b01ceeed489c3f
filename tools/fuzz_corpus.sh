#!/usr/bin/env bash
# Seed corpora for the fuzz targets (tests/fuzz) from cardiobo's own outputs: a 400-node heart
# (with fewer, `prepare` finds meshfree points short of the 4 neighbours a linear basis needs) and
# what the pipeline makes of it (prepared heart, θ, dataset, VAE, measurement, simulation, estimate
# and its checkpoint), its exports (openCARP, OBJ/PLY/VTK torso, electrode CSV, ECG CSV), the
# shipped configs, and the hand-written seeds of tests/data/fuzz/<target>/.
#   tools/fuzz_corpus.sh CARDIOBO_BINARY CORPUS_DIR
# Makes CORPUS_DIR/<target>/ for every target. The pipeline's files are made once (CORPUS_DIR/work);
# a step that fails is reported and skipped (and tried again next time), so the corpus is as rich
# as the binary allows.
set -uo pipefail
cd "$(dirname "$0")/.."
[[ $# -eq 2 ]] || { echo "usage: $0 CARDIOBO_BINARY CORPUS_DIR" >&2; exit 2; }
bin=$1 corpus=$2
work=$corpus/work
mkdir -p "$work"

# Under MPI, cardiobo started without mpirun is a singleton; isolated, it starts no daemon.
export OMP_NUM_THREADS=1 OMPI_MCA_ess_singleton_isolated=1
# The binary may be the fuzz build's (ASan): its leak report at exit is no concern of the corpus.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0}
short="--set time.duration_ms=40"

step() {
  local output=$1
  shift
  [[ -e $output ]] && return 0
  if ! "$bin" "$@" >"$work/last.log" 2>&1; then
    echo "fuzz_corpus: skipped (failed): cardiobo $* — $(tail -n 1 "$work/last.log")" >&2
    return 1
  fi
}

step "$work/heart.h5" geometry -q --nodes 400 --set torso.subdivisions=3 -o "$work/heart.h5"
if [[ ! -e $work/prepared.h5 ]]; then
  cp "$work/heart.h5" "$work/preparing.h5" &&
    step "$work/prepared.h5" prepare -q "$work/preparing.h5" --set conductivity.calibrate=false &&
    mv "$work/preparing.h5" "$work/prepared.h5"
fi
step "$work/train.h5" dataset -q "$work/prepared.h5" -o "$work/train.h5" --samples 60 --seed 2
step "$work/vae.h5" train -q "$work/prepared.h5" "$work/train.h5" -o "$work/vae.h5" --epochs 1 --hidden 16 --seed 3
step "$work/theta.h5" decode -q "$work/prepared.h5" "$work/vae.h5" --z 0,0 -o "$work/theta.h5"
step "$work/measured.h5" synth -q "$work/prepared.h5" --infarct "segments=7,8 theta=0.5" $short --seed 4 -o "$work/measured.h5"
step "$work/simulation.h5" simulate -q "$work/prepared.h5" --infarct "segments=7" --duration 40 -o "$work/simulation.h5"
step "$work/estimate.h5" estimate -q "$work/prepared.h5" "$work/vae.h5" --ecg "$work/measured.h5" -o "$work/estimate.h5" \
  --budget 6 --seed 5 $short
step "$work/heart.pts" export -q "$work/heart.h5" --opencarp "$work/heart" --torso "$work/torso.obj" \
  --electrodes "$work/electrodes.csv"
step "$work/torso.ply" export -q "$work/heart.h5" --torso "$work/torso.ply"
step "$work/torso.vtk" export -q "$work/heart.h5" --torso "$work/torso.vtk"
step "$work/measured.csv" ecg export -q "$work/measured.h5" -o "$work/measured.csv"

seed() {  # seed TARGET NAME [PREFIX_BYTES] < content
  local folder=$corpus/$1
  mkdir -p "$folder"
  { printf '%b' "${3:-}"; cat; } >"$folder/$2"
}
present() { [[ -s $1 ]]; }

for target in hdf5_files yaml_config infarct_spec opencarp_mesh surface_files electrode_csv ecg_table; do
  mkdir -p "$corpus/$target"
  cp tests/data/fuzz/"$target"/* "$corpus/$target/" 2>/dev/null
done
for file in heart.h5 prepared.h5 train.h5 vae.h5 theta.h5 measured.h5 simulation.h5 estimate.h5 estimate.h5.checkpoint.h5; do
  present "$work/$file" && cp "$work/$file" "$corpus/hdf5_files/$file"
done
for yaml in configs/simulation.yaml; do seed yaml_config "forward_$(basename "$yaml")" 'f' <"$yaml"; done
for yaml in configs/hearts/*.yaml; do seed yaml_config "geometry_$(basename "$yaml")" 'g' <"$yaml"; done
for yaml in configs/experiments/*.yaml; do seed yaml_config "study_$(basename "$yaml")" 's' <"$yaml"; done
if present "$work/heart.pts"; then
  # The openCARP target reads one input cut at "%%" lines into .pts, .elem and .lon.
  { cat "$work/heart.pts"; printf '\n%%%%\n'; cat "$work/heart.elem"; printf '\n%%%%\n'; cat "$work/heart.lon"; } |
    seed opencarp_mesh heart_export
fi
present "$work/torso.obj" && seed surface_files torso.obj 'o' <"$work/torso.obj"
present "$work/torso.ply" && seed surface_files torso.ply 'p' <"$work/torso.ply"
present "$work/torso.vtk" && seed surface_files torso.vtk 'v' <"$work/torso.vtk"
present "$work/electrodes.csv" && seed electrode_csv electrodes.csv <"$work/electrodes.csv"
# \x10: the ecg_table target's "time column t_ms" choice, as `ecg export` writes it.
present "$work/measured.csv" && seed ecg_table measured.csv '\x10' <"$work/measured.csv"
echo "fuzz_corpus: $(find "$corpus" -path "$work" -prune -o -type f -print | wc -l) seeds in $corpus"
