#!/usr/bin/env bash
# A turntable video: the camera orbits the dancer once while "flair" loops twice.
set -euo pipefail
skinrender --anim flair --loops 2 --turntable --out out/turntable.mp4 --overwrite "$@"
