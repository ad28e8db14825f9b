#!/usr/bin/env bash
# Runs every test: native (cargo test), wasm under node (wasm-pack test --node), and the
# browser tests (www-tests, headless Debian Chromium). Installs what is missing first.
set -euo pipefail
cd "$(dirname "$0")/.."
bash .ci/setup.sh test
start=$(date +%s)
echo "== cargo test" >&2
cargo test --release --locked
echo "== wasm-pack test --node" >&2
# The same wasm features as the page's build (web/build.sh).
export CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUSTFLAGS="${CARGO_TARGET_WASM32_UNKNOWN_UNKNOWN_RUSTFLAGS:--C target-feature=+simd128}"
wasm-pack test --node --release
echo "== www-tests (Chromium)" >&2
bash web/build.sh
(cd www-tests && node --test --test-concurrency=1 tests/)
echo "all tests passed in $(( $(date +%s) - start )) s" >&2
