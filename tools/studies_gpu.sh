#!/usr/bin/env bash
# The paper's studies on a GPU machine (docs/results.md): the inputs (tools/study_inputs.sh), then
# synthetic27, mismatch27 and ablation27 in turn, each resumed where it stopped when run again
# (`cardiobo experiment` skips finished runs and replays checkpoints). Stops starting a study once
# fewer than 40 s of SECONDS remain; a study cut short keeps its runs in out/<study>/runs.
#   CARDIOBO=build-cuda/bin/cardiobo tools/studies_gpu.sh [SECONDS] [LOG_FOLDER]
# With LOG_FOLDER (e.g. a job's scratch or $OUT), the log goes there with one .tar.gz per study:
# its results once finished, else its run files.
set -uo pipefail
cd "$(dirname "$0")/.."
limit=${1:-86400}
logs=${2:-out}
mkdir -p out "$logs"
logs=$(cd "$logs" && pwd)
export CARDIOBO=${CARDIOBO:-build-cuda/bin/cardiobo} PYTHON=${PYTHON:-/usr/bin/python3}
log="$logs/studies_gpu.log"
if [ ! -f out/inputs.done ]; then
  /usr/bin/time -f "study inputs %e s" tools/study_inputs.sh --device cuda >> "$log" 2>&1 && touch out/inputs.done
  tail -2 "$log"
fi
for study in synthetic27 mismatch27 ablation27; do
  [ -f "out/$study.done" ] && continue
  left=$((limit - SECONDS - 20))
  [ "$left" -lt 40 ] && break
  /usr/bin/time -f "$study %e s (this run)" timeout "$left" "$CARDIOBO" experiment \
    "configs/experiments/$study.yaml" -o "out/$study" --device cuda >> "$log" 2>&1 && touch "out/$study.done"
  tr '\r' '\n' < "$log" | grep -vE "simulating .*%" | tail -3
  if [ -f "out/$study.done" ]; then
    (cd out && tar -czf "$logs/$study.tar.gz" "$study/results.h5" "$study/results.csv" "$study/summary.md")
  elif [ -d "out/$study/runs" ]; then
    (cd out && tar -czf "$logs/$study.tar.gz" "$study/runs")
  fi
  echo "$study: $(find "out/$study/runs" -name "*.h5" ! -name "*.checkpoint.h5" 2>/dev/null | wc -l) runs finished"
done
