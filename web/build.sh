#!/usr/bin/env bash
# Compiles the crate to wasm for the page and its worker (web/pkg/vtools.js + vtools_bg.wasm).
set -euo pipefail
cd "$(dirname "$0")/.."
wasm-pack build --release --target web --out-dir web/pkg --no-typescript --no-pack >&2 \
  || { echo "build-web: wasm-pack build failed" >&2; exit 1; }
