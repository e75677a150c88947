#!/usr/bin/env bash
# One loop of "rumba", sampled at fmod(t, max_time): the frame after the last would be frame 0
# again, so the sequence repeats without a hitch.
set -euo pipefail
skinrender --anim rumba --loops 1 --out out/rumba/ --overwrite "$@"
