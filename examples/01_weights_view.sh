#!/usr/bin/env bash
# Check a skin: the first three influence weights of every vertex as red, green and blue.
# Smooth colour gradients across the elbows and knees mean the weights blend as they should.
set -euo pipefail
skinrender --anim hip-hop --shade weights --frames 1 --out out/weights/ --overwrite "$@"
