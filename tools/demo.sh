#!/usr/bin/env bash
# The demo: runs whatever part of the pipeline is built, on simulated devices.
set -euo pipefail
build="$1"; shift || true
echo "paonav demo: the programs are not built yet; nothing to run." >&2
exit 1
