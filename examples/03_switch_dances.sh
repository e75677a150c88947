#!/usr/bin/env bash
# Smooth switching between the three dances: hip-hop, then rumba blended in over 0.5 s at t=2,
# then flair blended in over 0.8 s at t=5 (lerp translation and scale, slerp rotation).
set -euo pipefail
skinrender --timeline "hip-hop@0, rumba@2+0.5, flair@5+0.8" --duration 6.6 --out out/switch.mp4 --overwrite "$@"
