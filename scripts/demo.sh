#!/usr/bin/env bash
# Set everything up (idempotent) and run the main job on a small default.
# Extra arguments go to `gargaml demo`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
source scripts/env.sh
exec gargaml demo "$@"
