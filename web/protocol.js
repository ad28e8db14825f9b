// The messages between the page (agent-client.js) and the model's Web Worker (agent-worker.js).
// Plain objects only (structured clone), so either side can be replaced or tested alone.
//
// The worker owns its own wasm instance and at most one AgentHandle at a time. The page pulls:
// the worker never steps on its own, it does one agent step per `step` request, so the page
// decides pace, pause and single steps, and the worker is busy with at most the one step the
// page asked for. Requests carry `id`; every reply repeats it. Messages about an agent also
// carry `run` (the page's run number), so replies for a run that was reset are recognised.
//
// worker -> page, once after loading:
//   {type: 'ready', models: [{name, simulates, updates}], defaults: AgentConfig, ms}
//     ms: time the wasm module took to load and warm up in the worker.
//   {type: 'error', id: null, message, fatal: true}       the wasm module did not load
//
// page -> worker:
//   {type: 'create', id, run, level, model, seed, config}
//     level: {id} (a built-in level) or {file, json} (a level file's text, authors' schema);
//     model: a name from `models`; seed: decimal string of a u64 (as `vtools agent --seed`);
//     config: JSON text, any subset of AgentConfig's fields (unknown fields are refused).
//     Replaces (and frees) the worker's previous agent.
//   -> {type: 'created', id, run, config: AgentConfig (defaults filled in), policy, sims}
//   {type: 'step', id, run}    one Agent::step
//   -> {type: 'event', id, run, line, policy, sims, ms, done}
//     line: the event's JSON text exactly as `vtools agent` prints it; policy: the policy
//     after the step; ms: the step's time in the worker (thinking time); done: the run is over.
//   {type: 'dispose', id, run} frees the agent  -> {type: 'disposed', id, run}
//
// Failure replies: {type: 'error', id, run, message, fatal}. `fatal` means the wasm instance
// trapped (a panic) and the worker must be replaced; otherwise it is a refused request (a bad
// config, an unknown model or level) and the worker stays usable.
//
// Policy (in `created` and `event`): {tools: [{tool, weight, mean: [x, y], sd: [sx, sy]}]}, px.

export const MSG = Object.freeze({
  READY: 'ready', CREATE: 'create', CREATED: 'created', STEP: 'step', EVENT: 'event', DISPOSE: 'dispose',
  DISPOSED: 'disposed', ERROR: 'error',
});

const U64_MAX = (1n << 64n) - 1n;

/** A seed typed by a person -> {seed: decimal string} or {error: message}. */
export function parseSeed(text) {
  const s = String(text ?? '').trim();
  if (!/^\d+$/.test(s) || BigInt(s) > U64_MAX) {
    return { error: `The seed must be a whole number from 0 to ${U64_MAX} (got '${s}').` };
  }
  return { seed: BigInt(s).toString() };
}

/** Config text typed by a person -> {config: object} or {error: message}; AgentConfig itself
 * checks field names and values (in the worker) and its message is shown as it is. */
export function parseConfig(text) {
  let v;
  try {
    v = JSON.parse(text);
  } catch (e) {
    return { error: `The parameters are not valid JSON: ${e.message}` };
  }
  if (v == null || typeof v !== 'object' || Array.isArray(v)) {
    return { error: 'The parameters must be one JSON object, e.g. {"n_sims": 4}.' };
  }
  return { config: v };
}

export function createMsg(id, run, { level, model, seed, config }) {
  return { type: MSG.CREATE, id, run, level, model, seed, config };
}

export function stepMsg(id, run) {
  return { type: MSG.STEP, id, run };
}

export function disposeMsg(id, run) {
  return { type: MSG.DISPOSE, id, run };
}
