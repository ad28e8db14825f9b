#!/usr/bin/env bash
# Compiles the crate to wasm for the page and its worker (web/pkg/vtools.js + vtools_bg.wasm).
set -euo pipefail
cd "$(dirname "$0")/.."
# wasm SIMD (Chromium 91+, Firefox 89+, Safari 16.4+, node 16.4+): rapier's vector math then runs
# in SIMD lanes, about 1.6 x faster, with bit-identical results (the digest tests check it).
export CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUSTFLAGS="${CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUSTFLAGS:--C target-feature=+simd128}"
wasm-pack build --release --target web --out-dir web/pkg --no-typescript --no-pack >&2 \
  || { echo "build-web: wasm-pack build failed" >&2; exit 1; }
# jsPsych and its plugins for web/jspsych-example.html, served from web/vendor/node_modules (no
# CDN), at the versions pinned in web/vendor/package-lock.json; installed again only when the
# lock file is newer than the installed tree.
if [ ! -f web/vendor/node_modules/.package-lock.json ] || [ web/vendor/package-lock.json -nt web/vendor/node_modules/.package-lock.json ]; then
  command -v npm >/dev/null || { echo "build-web: npm not found (needed for jsPsych in web/vendor)" >&2; exit 1; }
  (cd web/vendor && npm ci --no-audit --no-fund --loglevel=error) >&2 \
    || { echo "build-web: npm ci in web/vendor failed" >&2; exit 1; }
fi
