#!/usr/bin/env bash
# Rebuild the example bags (see README.md). Run from anywhere inside the workspace venv:
#   . .venv/bin/activate && bags/make_bags.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
data="$here/../src/golf_tracking/golf_tracking/data/cmu_golf"
cd "$here"
rm -rf face_on_driver down_the_line small_golfer
golf-swing synth --mocap "$data/64_08.bvh" --out face_on_driver \
    --view face-on --size 320x240 --fps 30 --seed 1
golf-swing synth --mocap "$data/variant_rig/64_05.bvh" --out down_the_line \
    --view down-the-line --size 320x240 --fps 30 --seed 2
golf-swing synth --mocap "$data/variant_rig/64_07.bvh" --out small_golfer \
    --view face-on --size 320x240 --fps 30 --body-scale 0.9 --seed 3
du -sh face_on_driver down_the_line small_golfer
