#!/usr/bin/env bash
# Reproduces the DiLiGenT "ball" numbers of docs/diligent.md: imports the data (all, odd and even
# views) with its ground-truth normals, fits both models with each loss on the odd views, predicts
# the even ones, and writes error pictures; then the same for Blinn-Phong with a sphere fitted to
# the mask (--geometry sphere). Usage: docs/diligent.sh [DATA_DIR] [OUT_DIR]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
data="${1:-$root/../shared/data/diligent-ball}"
out="${2:-$root/build/diligent}"
phongfit="${PHONGFIT:-$root/build/phongfit}"
mkdir -p "$out/pictures"
for views in all odd even; do
  "$phongfit" import diligent "$data" --views "$views" -o "$out/$views.json"
done
for model in blinn-phong phong; do
  "$phongfit" fit "$out/all.json" --model "$model" -o "$out/$model-all.json"
  for loss in none huber cauchy; do
    fit="$out/$model-$loss-odd.json"
    "$phongfit" fit "$out/odd.json" --model "$model" --loss "$loss" -o "$fit"
    "$phongfit" compare --scene "$out/even.json" -m "$fit" --metrics "$out/$model-$loss-even-errors.json" \
      -o "$out/pictures/$model-$loss.png" 2>&1 | tail -n 1
  done
done
for views in odd even; do
  "$phongfit" import diligent "$data" --views "$views" --geometry sphere -o "$out/sphere-$views.json"
done
"$phongfit" fit "$out/sphere-odd.json" -o "$out/sphere-blinn-phong-none-odd.json"
"$phongfit" compare --scene "$out/sphere-even.json" -m "$out/sphere-blinn-phong-none-odd.json" \
  --metrics "$out/sphere-blinn-phong-none-even-errors.json" -o "$out/pictures/sphere.png" 2>&1 | tail -n 1
