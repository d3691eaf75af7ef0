#!/usr/bin/env bash
# Set up everything bingrasp needs: .venv (Python 3.11: bpy 5.0.1, pybullet, trimesh, torch, ...)
# and, with --compat, the Blender 4.2 LTS and newest-bpy environments the tests also use.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/_env.sh
setup_main_venv
if [ "${1:-}" = "--compat" ]; then
    setup_compat_venvs
fi
echo "[setup] done"
