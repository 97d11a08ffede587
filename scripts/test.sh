#!/usr/bin/env bash
# Set everything up (idempotent) and run the whole test suite with plain pytest.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -m "not slow"`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
source scripts/env.sh
exec python -m pytest "$@"
