#!/usr/bin/env bash
# Builds the wasm module and serves the game on http://127.0.0.1:${PORT:-8080}/
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/setup.sh build
bash web/build.sh
port="${PORT:-8080}"
echo "Serving the game at http://127.0.0.1:${port}/  (watch the model: http://127.0.0.1:${port}/?watch=1; Ctrl-C stops)"
exec node www-tests/server.mjs web "$port"
