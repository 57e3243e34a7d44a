#!/usr/bin/env bash
# Refreshes docs/screenshots/ (pictures and e2e-report.json) from a run of the
# end-to-end tests against the built page. The normal test run writes them to
# target/e2e/ so that testing never changes tracked files.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/build-web.sh
UPDATE_DOCS=1 SOAK_SECONDS=${SOAK_SECONDS:-180} node tests/e2e/playground.mjs
