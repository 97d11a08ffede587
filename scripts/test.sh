#!/usr/bin/env bash
# Set everything up (idempotent) and run the whole test suite with plain pytest,
# one pytest-xdist worker per core (GARGAML_TEST_WORKERS=N to choose, 0 for none).
# A file's tests stay on one worker (--dist loadfile): module fixtures are built once.
# Extra arguments go to pytest, e.g. `bash scripts/test.sh -m "not slow"`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
source scripts/env.sh
workers="${GARGAML_TEST_WORKERS:-auto}"
if [[ "$workers" == 0 ]]; then
  exec python -m pytest "$@"
fi
exec python -m pytest -n "$workers" --dist loadfile "$@"
