// The model's logs: every event as JSON (with level, model, seed and config), and the run in the
// authors' CSV schema for model runs (Trial,Idx,AttemptNum,TotalAttempts,Tool,PosX,PosY), the
// format `vtools eval` writes and `vtools compare --model` reads.

export const MODEL_CSV_COLUMNS = ['Trial', 'Idx', 'AttemptNum', 'TotalAttempts', 'Tool', 'PosX', 'PosY'];

/** A u64 seed (decimal string) as JSON: a number when exact in JS, else the string. */
function seedJSON(seed) {
  const n = Number(seed);
  return Number.isSafeInteger(n) ? String(n) : JSON.stringify(String(seed));
}

/**
 * The run as one JSON document. `lines` are the events' JSON texts as the wasm agent wrote
 * them, which are the lines `vtools agent LEVEL --model M --seed S --config FILE` prints:
 * they go in unchanged (one per line), so no float is reformatted. `extra` (game outcomes,
 * timings) goes after the events.
 */
export function runDocument({ level, model, seed, config }, lines, extra = {}) {
  const head = `{"format":"vtools-agent-run","level":${JSON.stringify(level)},"model":${JSON.stringify(model)},` +
    `"seed":${seedJSON(seed)},"config":${JSON.stringify(config)}`;
  const tail = Object.entries(extra).map(([k, v]) => `,\n${JSON.stringify(k)}:${JSON.stringify(v)}`).join('');
  return `${head},"events":[\n${lines.join(',\n')}\n]${tail}}\n`;
}

/**
 * The run's CSV rows: one per placement, AttemptNum from 0; TotalAttempts is the placement
 * that solved it, or `maxAttempts` for a run that gave up (the authors' convention, so an
 * unsolved run has 11 rows with TotalAttempts 11 by default). Only for a finished run.
 */
export function runCSV({ level, idx = 0 }, actions, { solved, maxAttempts }) {
  const total = solved ? actions.length : maxAttempts;
  const lines = [MODEL_CSV_COLUMNS.join(',')];
  actions.forEach((a, i) => lines.push([level, idx, i, total, a.tool, String(a.x), String(a.y)].join(',')));
  return lines.join('\n') + '\n';
}
