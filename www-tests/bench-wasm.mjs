// `vtools bench` compiled to wasm, under node: node www-tests/bench-wasm.mjs [CSV] [PER_LEVEL]
// Needs the web build (bash web/build.sh). Prints the table, then the JSON report.
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import path from 'node:path';

const root = path.dirname(path.dirname(fileURLToPath(import.meta.url)));
const { initSync, benchPlacements } = await import(path.join(root, 'web/pkg/vtools.js'));
initSync({ module: readFileSync(path.join(root, 'web/pkg/vtools_bg.wasm')) });
const csv = readFileSync(process.argv[2] ?? path.join(root, 'tests/data/humans_original.csv'), 'utf8');
const perLevel = Number(process.argv[3] ?? 15);
benchPlacements(csv, 1); // compile and warm up once, untimed
const r = benchPlacements(csv, perLevel);
for (const [k, b] of Object.entries(r.levels)) {
  console.log(`${k.padEnd(14)} ${String(b.placements).padStart(4)} ${b.median_ms.toFixed(2).padStart(8)} ms ${b.placements_per_s.toFixed(1).padStart(8)}/s`);
}
console.log(`${'ALL'.padEnd(14)} ${String(r.placements).padStart(4)} ${r.median_ms.toFixed(2).padStart(8)} ms ${r.placements_per_s.toFixed(1).padStart(8)}/s`);
console.log(JSON.stringify({ median_ms: r.median_ms, placements_per_s: r.placements_per_s, levels: r.levels }));
