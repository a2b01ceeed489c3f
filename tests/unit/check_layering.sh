#!/bin/sh
# The layering rules of docs/architecture.md ("The rooms"), checked on the sources:
#   io       the core (src/core and include/cardiobo/<room>/, every room but io) includes no io
#            header (cardiobo/io/*, src/io's private io/*) and no file-format library (HDF5, yaml-cpp);
#   cuda     src/core never asks whether CUDA is built (CARDIOBO_HAVE_CUDA): backends are chosen
#            at run time behind the interfaces of forward/backend.hpp;
#   backends src/core includes no backend folder (cuda/*, cpu/*);
#   rooms    each room of the core includes only itself and the rooms it may use (the table in ROOMS below and
#            in docs/architecture.md): a header of include/cardiobo/ROOM/ or a file of src/core/ROOM/
#            names no cardiobo/OTHER/ or core/OTHER/ header of a room it may not use.
# Usage: check_layering.sh SOURCE_DIR io|cuda|backends|rooms. Prints each offending line; exit 1 if any.
set -u
root=${1:?usage: check_layering.sh SOURCE_DIR io|cuda|backends|rooms}
check=${2:?usage: check_layering.sh SOURCE_DIR io|cuda|backends|rooms}
cd "$root" || exit 2
# room: the rooms it may include besides its own
ROOMS="support:
geometry:support
forward:support geometry
learning:support geometry
backend:support geometry forward learning
inference:support geometry forward learning
study:support geometry forward learning inference"
core_files=$(find src/core -type f; find include/cardiobo -mindepth 2 -name '*.hpp' ! -path 'include/cardiobo/io/*')
case "$check" in
  io)
    found=$(grep -nE '^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"]((cardiobo/)?io/|hdf5|H5[A-Za-z]*\.h|yaml-cpp/)' \
              $core_files)
    what="core includes an io header or a file-format library (move the call to src/io, or the type to a core header)" ;;
  cuda)
    found=$(grep -rn 'CARDIOBO_HAVE_CUDA' src/core)
    what="src/core tests CARDIOBO_HAVE_CUDA (choose the backend at run time, behind forward/backend.hpp)" ;;
  backends)
    found=$(grep -rnE '^[[:space:]]*#[[:space:]]*include[[:space:]]*"(cuda|cpu)/' src/core)
    what="src/core includes a backend's private header (src/cuda, src/cpu)" ;;
  rooms)
    found=
    known=$(echo "$ROOMS" | cut -d: -f1 | tr '\n' ' ')
    for folder in include/cardiobo/* src/core/*; do
      [ -d "$folder" ] || { found="$found
$folder: a file outside the rooms"; continue; }
      room=$(basename "$folder")
      [ "$room" = io ] && [ "$folder" = include/cardiobo/io ] && continue
      case " $known " in *" $room "*) ;; *) found="$found
$folder: not a room of the table"; continue ;; esac
      allowed="$room $(echo "$ROOMS" | grep "^$room:" | cut -d: -f2)"
      lines=$(grep -rnE '^[[:space:]]*#[[:space:]]*include[[:space:]]*[<"](cardiobo|core)/[a-z_]+/' "$folder")
      bad=$(echo "$lines" | while IFS= read -r line; do
        [ -n "$line" ] || continue
        used=$(echo "$line" | sed -E 's|.*include[[:space:]]*[<"](cardiobo\|core)/([a-z_]+)/.*|\2|')
        [ "$used" = io ] && continue  # the io check's business
        case " $allowed " in *" $used "*) ;; *) echo "$line  ($room may not include $used)" ;; esac
      done)
      [ -z "$bad" ] || found="$found
$bad"
    done
    found=$(echo "$found" | sed '/^$/d')
    what="a room includes a room it may not use (docs/architecture.md, \"The rooms\")" ;;
  *)
    echo "check_layering.sh: unknown check '$check' (io, cuda, backends, rooms)" >&2
    exit 2 ;;
esac
if [ -n "$found" ]; then
  echo "layering ($check): $what:"
  echo "$found"
  exit 1
fi
echo "layering ($check): ok"
