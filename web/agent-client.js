// The page's side of the model worker (see protocol.js): requests as promises, replies matched
// by id. A worker whose wasm instance trapped is replaced on the next `create`.

import { MSG, createMsg, stepMsg, disposeMsg } from './protocol.js';

export class AgentError extends Error {
  constructor(message, fatal) {
    super(message);
    this.name = 'AgentError';
    this.fatal = fatal;
  }
}

export class AgentClient {
  /** @param {object} opts  onFatal(message): the worker failed outside any request */
  constructor({ onFatal = () => {} } = {}) {
    this.onFatal = onFatal;
    this.nextId = 1;
    this.pending = new Map();
    this.spawn();
  }

  spawn() {
    this.worker?.terminate();
    this.info = null;
    this.worker = new Worker(new URL('./agent-worker.js', import.meta.url), { type: 'module' });
    this.ready = new Promise((resolve, reject) => {
      this.readyResolve = resolve;
      this.readyReject = reject;
    });
    // Nobody may be waiting yet; the rejection is reported through onFatal instead.
    this.ready.catch(() => {});
    this.worker.onmessage = (e) => this.receive(e.data);
    // A module that fails to load or a throw outside a handler (a worker cannot report those).
    this.worker.onerror = (e) => {
      e.preventDefault?.();
      this.fail(`the model worker failed: ${e.message || 'it could not be loaded'}`);
    };
  }

  fail(message) {
    this.readyReject(new AgentError(message, true));
    for (const p of this.pending.values()) p.reject(new AgentError(message, true));
    this.pending.clear();
    this.broken = message;
    this.onFatal(message);
  }

  receive(m) {
    if (m.type === MSG.READY) {
      this.info = { models: m.models, defaults: m.defaults, loadMs: m.ms };
      this.readyResolve(this.info);
      return;
    }
    if (m.id == null) {
      if (m.type === MSG.ERROR) this.fail(m.message);
      return;
    }
    const p = this.pending.get(m.id);
    if (!p) return;
    this.pending.delete(m.id);
    if (m.type === MSG.ERROR) {
      if (m.fatal) this.broken = m.message;
      p.reject(new AgentError(m.message, m.fatal));
    } else {
      p.resolve(m);
    }
  }

  request(msg) {
    return new Promise((resolve, reject) => {
      this.pending.set(msg.id, { resolve, reject });
      this.worker.postMessage(msg);
    });
  }

  /** A new agent for run `run`: {level, model, seed, config} (see protocol.js). */
  async create(run, spec) {
    if (this.broken) {
      this.broken = null;
      this.spawn();
    }
    await this.ready;
    return this.request(createMsg(this.nextId++, run, spec));
  }

  /** One step of run `run` -> the `event` reply. */
  step(run) {
    return this.request(stepMsg(this.nextId++, run));
  }

  dispose(run) {
    if (this.broken) return Promise.resolve();
    return this.request(disposeMsg(this.nextId++, run)).catch(() => {});
  }

  terminate() {
    this.worker.terminate();
  }
}
