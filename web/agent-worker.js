// The model's Web Worker (a module worker): loads its own wasm instance and runs one
// AgentHandle, one step per request, so the page's main thread never waits on the model.
// Messages: see protocol.js.

import init, * as wasm from './pkg/vtools.js';
import { MSG } from './protocol.js';

let agent = null;
let agentRun = null;
// A trapped instance (a Rust panic) cannot be trusted afterwards: every later request fails.
let broken = null;

const post = (m) => self.postMessage(m);

function dispose() {
  if (agent) agent.free();
  agent = null;
  agentRun = null;
}

function message(e) {
  return e instanceof Error ? e.message : String(e);
}

// A JsError from the crate is an ordinary refusal; anything else (RuntimeError: unreachable,
// out of memory) means the wasm instance trapped.
function isTrap(e) {
  return e instanceof WebAssembly.RuntimeError;
}

function handle(m) {
  if (broken) {
    post({ type: MSG.ERROR, id: m.id, run: m.run, message: broken, fatal: true });
    return;
  }
  try {
    switch (m.type) {
      case MSG.CREATE: {
        dispose();
        const seed = BigInt(m.seed);
        agent = m.level.json != null
          ? wasm.AgentHandle.fromJson(m.level.file, m.level.json, m.model, m.config, seed)
          : new wasm.AgentHandle(m.level.id, m.model, m.config, seed);
        agentRun = m.run;
        post({ type: MSG.CREATED, id: m.id, run: m.run, config: agent.config(), policy: agent.policy(), sims: agent.sims() });
        break;
      }
      case MSG.STEP: {
        if (!agent || agentRun !== m.run) throw new Error(`no agent for run ${m.run} (reset or not created)`);
        const t0 = performance.now();
        const line = agent.step();
        const ms = performance.now() - t0;
        post({ type: MSG.EVENT, id: m.id, run: m.run, line, policy: agent.policy(), sims: agent.sims(), ms, done: agent.isDone() });
        break;
      }
      case MSG.DISPOSE:
        if (agentRun === m.run) dispose();
        post({ type: MSG.DISPOSED, id: m.id, run: m.run });
        break;
      default:
        throw new Error(`unknown message type '${m.type}'`);
    }
  } catch (e) {
    const fatal = isTrap(e);
    if (fatal) {
      broken = `the model crashed: ${message(e)}`;
      agent = null;
    }
    post({ type: MSG.ERROR, id: m.id, run: m.run, message: fatal ? broken : message(e), fatal });
  }
}

// Messages that arrive while the module loads wait for it, in order.
const ready = (async () => {
  const t0 = performance.now();
  await init();
  // Compile the physics and agent code paths now, not during the first Start: a tiny run.
  const warm = new wasm.AgentHandle('Intro', 'ssup', '{"n_sims": 1, "n_init_per_tool": 1, "max_attempts": 1}', 0n);
  try {
    for (let i = 0; i < 3 && !warm.isDone(); i++) warm.step();
  } finally {
    warm.free();
  }
  post({ type: MSG.READY, models: wasm.agentModels(), defaults: wasm.agentDefaults(), ms: performance.now() - t0 });
})();

ready.catch((e) => {
  broken = `the model's wasm module did not load: ${message(e)}`;
  post({ type: MSG.ERROR, id: null, message: broken, fatal: true });
});

self.onmessage = (e) => {
  ready.then(() => handle(e.data), () => handle(e.data));
};
