#!/usr/bin/env bash
# Retargeting (DESIGN.md 4c): Xbot dances Michelle's SambaDance. The two Mixamo characters share
# joint names but not joint axes or proportions, so --retarget auto (the default) retargets by
# humanoid roles instead of matching names; then the same with the roles given by hand in
# mixamo_roles.toml beside this script (a template for a rig whose names are not recognised).
# Set SKINRENDER_MODELS to the folder holding Xbot.glb and Michelle.glb (default: ../shared/models
# next to this repository).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
models="${SKINRENDER_MODELS:-$here/../../shared/models}"
skinrender "$models/Xbot.glb" --anim "$models/Michelle.glb:SambaDance" --start 3 --duration 2 \
    --ground --out out/xbot_samba.mp4 --overwrite "$@"
skinrender "$models/Xbot.glb" --anim "$models/Michelle.glb:SambaDance" --retarget "$here/mixamo_roles.toml" \
    --start 8 --frames 1 --ground --out out/xbot_samba_mapped.png --overwrite "$@"
