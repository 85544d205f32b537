#!/usr/bin/env bash
# Reproduces the per-pixel figures of docs/varying.md: for each painted object of uw-objects, the
# odd views fitted with the normals estimated from them (normal_gt_odd.txt), one material and kd
# per pixel, both predicting the even views; then the DiLiGenT ball the same way, and its kd map's
# spread. Writes the comparison pictures and the kd previews to OUT_DIR.
# Usage: docs/varying.sh [SHARED_DATA_DIR] [OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
data="${1:-$root/../shared/data}"
out="${2:-$root/build/varying}"
phongfit="${PHONGFIT:-$root/build/phongfit}"
mkdir -p "$out"
held_out() {  # NAME FOLDER [NORMALS_FILE]
  local name="$1" dir="$2" normals=()
  if [ $# -gt 2 ]; then normals=(--normals-file "$3"); fi
  for views in odd even; do
    "$phongfit" import diligent "$dir" --views "$views" "${normals[@]}" -o "$out/$name-$views.json"
  done
  # The uniform fit may be not usable (exit 1: a shininess on its bound, say); its
  # predictions are measured all the same.
  "$phongfit" fit "$out/$name-odd.json" -q -o "$out/$name-uniform.json" || true
  "$phongfit" fit "$out/$name-odd.json" -q --vary kd -o "$out/$name-varying.json" || true
  for fit in uniform varying; do
    echo -n "$name, $fit: "
    "$phongfit" compare --scene "$out/$name-even.json" -m "$out/$name-$fit.json" --relative \
      --error-range 0.5 -o "$out/$name-$fit.jpg" --metrics "$out/$name-$fit-errors.json" 2>&1 |
      tail -n 1
  done
}
held_out rock "$data/uw-objects/rock" normal_gt_odd.txt
held_out buddha "$data/uw-objects/buddha" normal_gt_odd.txt
held_out ball "$data/diligent-ball"
"$phongfit" import diligent "$data/diligent-ball" -o "$out/ball-all.json"
"$phongfit" fit "$out/ball-all.json" -q --vary kd -o "$out/ball-all-varying.json"
python3 -c "import json, sys; f = json.load(open(sys.argv[1]))['fit']; \
print('ball, kd over pixels:', json.dumps(f['kd_over_pixels']), 'rmse', f['rmse'], \
'one material', f['uniform']['rmse'])" "$out/ball-all-varying.json"
