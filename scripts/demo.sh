#!/usr/bin/env bash
# Set everything up (idempotent) and run the main job on a small default.
# (a short SAC+HER run on FetchReach over ROS, then its test-zone success). Extra
# arguments go to `gargaml train`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
source scripts/env.sh
exec gargaml train "$@"
