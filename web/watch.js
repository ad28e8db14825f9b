// "Watch the model" (?watch=1, or ?watch=split beside a person playing): the SSUP agent or an
// ablation runs in a Web Worker (agent-worker.js, its own wasm instance) and this page shows
// what it does, event by event: the policy, prior samples, imagined proposals with their
// rewards, imagined trajectories, and every real attempt, which this page plays with its own
// Game in a LevelPlayer exactly as a person's placement (so the outcome shown is the game's).
//
// Pacing: the page pulls one event at a time (protocol.js). While running it asks for the next
// event as soon as the last one is shown, except while a real attempt plays: the model "sees"
// the outcome before it thinks on. Pause stops showing and asking at once (an event already
// being computed is kept for the next Step); Step shows exactly one event.
//
// The overlay's layers (policy, samples, paths, attempts, rewards) are the panel's checkboxes,
// kept in the link as `layers=`. Beside the scene the panel scrolls within the window; in a
// narrow window (phone, portrait tablet) it goes under the scene and the page scrolls.

import { LevelPlayer } from './play.js';
import { AgentClient } from './agent-client.js';
import { parseSeed, parseConfig } from './protocol.js';
import { AgentOverlay, TOOL_COLORS, LAYERS } from './overlay.js';
import { runDocument, runCSV } from './agent-log.js';
import { download, safeName } from './log.js';

const $ = (id) => document.getElementById(id);
const TERMINAL = new Set(['solved', 'gave_up']);
const IMAGINED = new Set(['prior_sample', 'proposal', 'simulated']);
const REASONS = { threshold: 'its imagined reward passed the threshold', best: 'the best imagined action after T proposals',
  direct: 'a model without simulation acts on its proposals' };
const fmt = (v, d = 1) => (Number.isFinite(v) ? v.toFixed(d) : '');
// Layout (CSS px, as in style.css): #app's padding, the gaps, the side head and goal text above
// a scene, the panel's width beside the scene and the narrowest scene column worth keeping
// beside it (below that the panel goes under the scene).
const PAD = 12, GAP = 16, HEADS = 32 + 32, PANEL_W = 340, MIN_COL = 440, MIN_SPLIT_COL = 300;

export class Watch {
  /**
   * @param {object} o  wasm (the page's module), human (the person's LevelPlayer), params
   *   (URLSearchParams), speed, onFatal
   */
  constructor({ wasm, human, params, speed = 1, onFatal }) {
    this.human = human;
    this.onFatal = onFatal;
    this.speed = speed;
    this.el = {
      panel: $('watch-panel'), model: $('watch-model'), seed: $('watch-seed'), config: $('watch-config'),
      paths: $('watch-paths'), pathsNote: $('watch-paths-note'), split: $('watch-split'), form: $('watch-form'),
      start: $('watch-start'), pause: $('watch-pause'), step: $('watch-step'), reset: $('watch-reset'),
      defaults: $('watch-defaults'), error: $('watch-error'), status: $('watch-status'), sims: $('watch-sims'),
      think: $('watch-think'), events: $('watch-events'), first: $('watch-first'), policy: $('watch-policy'),
      attempts: $('watch-attempts'), json: $('watch-json'), csv: $('watch-csv'), modelName: $('model-name'),
      layers: [...$('watch-layers').querySelectorAll('input[data-layer]')],
    };
    document.body.classList.add('watch-mode');
    $('watch').hidden = false;
    // In split view the person's attempt counter sits above the person's scene.
    $('human-head').append($('attempts-box'));
    this.labelPlacements();
    this.player = new LevelPlayer(wasm, {
      canvas: $('model-scene'), stage: $('model-stage'), banner: $('model-banner'), tip: $('model-tip'),
      tools: $('model-tools'), reset: null, attempts: $('model-attempt-count'), goalText: $('model-goal-text'), hint: null,
    }, {
      interactive: false, toolColors: TOOL_COLORS, speed,
      // Long enough to read the result, short enough not to dominate a run of 11 attempts.
      autoResetMs: Math.round(1200 / speed),
      onEvent: (type, d) => this.onPlayer(type, d), onFatal: (e) => this.playerFatal(e),
    });
    this.overlay = new AgentOverlay($('model-overlay'), $('model-scene'));
    this.scene = null;
    this.client = new AgentClient({ onFatal: (m) => this.fail(m) });
    this.run = null;
    this.runSeq = 0;
    this.state = 'loading';
    this.level = null;
    this.params = params;
    this.bind();
    this.initLayers();
    this.el.split.checked = params.get('watch') === 'split';
    this.applySplit();
    this.setState('loading');
  }

  /** Resolves when the worker's wasm is loaded and the form is filled. */
  async ready() {
    const info = await this.client.ready;
    this.info = info;
    const sel = this.el.model;
    sel.replaceChildren(...info.models.map((m) => new Option(m.name, m.name)));
    const want = this.params.get('model');
    if (want) {
      if (!info.models.some((m) => m.name === want)) this.showError(`There is no model '${want}'; showing ssup.`);
      else sel.value = want;
    }
    const seed = this.params.get('seed');
    if (seed != null) this.el.seed.value = seed;
    this.hasPaths = Object.hasOwn(info.defaults, 'record_paths');
    this.el.paths.disabled = !this.hasPaths;
    this.el.pathsNote.hidden = this.hasPaths;
    this.el.paths.checked = this.hasPaths && this.params.get('paths') !== '0';
    this.fillDefaults();
    this.setState('idle');
    return info;
  }

  /** The footer counts the person's placements only (the model's are in the panel's logs). */
  labelPlacements() {
    const label = $('data-label');
    if (label) label.textContent = 'Your placements:';
    $('data-box')?.setAttribute('title', "Only a person's placements (side by side); the model's attempts are in the panel and its logs.");
  }

  /** The overlay's layers from `layers=` (names from LAYERS, comma-separated; absent: all). */
  initLayers() {
    const want = this.params.get('layers');
    if (want != null) {
      const names = new Set(want.split(',').map((n) => n.trim()));
      for (const b of this.el.layers) b.checked = names.has(b.dataset.layer);
    }
    for (const b of this.el.layers) b.addEventListener('change', () => this.applyLayers(true));
    this.applyLayers(false);
  }

  applyLayers(keepInUrl) {
    const on = this.el.layers.filter((b) => b.checked).map((b) => b.dataset.layer);
    this.overlay.setLayers(on);
    if (!keepInUrl) return;
    const url = new URL(location.href);
    if (LAYERS.every((l) => on.includes(l))) url.searchParams.delete('layers');
    else url.searchParams.set('layers', on.join(','));
    url.search = url.searchParams.toString().replace(/%2C/g, ','); // layers=policy,paths
    history.replaceState(null, '', url);
  }

  /** The model's player failed: while loading a level, the level is broken (see loadScene). */
  playerFatal(e) {
    if (this.loadingScene) this.loadError = e;
    else this.onFatal(e);
  }

  bind() {
    const e = this.el;
    e.start.addEventListener('click', () => this.start());
    e.pause.addEventListener('click', () => this.pause());
    e.step.addEventListener('click', () => this.stepOnce());
    e.reset.addEventListener('click', () => this.reset());
    e.defaults.addEventListener('click', () => this.fillDefaults());
    e.split.addEventListener('change', () => this.applySplit());
    e.model.addEventListener('change', () => this.setState(this.state));
    e.json.addEventListener('click', () => this.downloadJSON());
    e.csv.addEventListener('click', () => this.downloadCSV());
  }

  fillDefaults() {
    // record_paths is the checkbox's business (the log records the value used).
    const { record_paths: _, ...rest } = this.info.defaults;
    this.el.config.value = JSON.stringify(rest, null, 1);
  }

  applySplit() {
    const split = this.el.split.checked;
    document.body.classList.toggle('split', split);
    const url = new URL(location.href);
    url.searchParams.set('watch', split ? 'split' : '1');
    history.replaceState(null, '', url);
    this.layout();
  }

  /** The level both sides show: a built-in id or {file, json}. */
  setLevel(spec) {
    this.discard();
    this.level = typeof spec === 'string' ? { id: spec, name: spec } : { file: spec.file, json: spec.json, name: spec.file.replace(/\.json$/i, '') };
    this.loadScene();
    this.showInChooser();
    // A level that cannot be read: the page's error says why; no empty scene and panel under it.
    $('watch').hidden = !this.scene;
    this.renderPanel();
    this.setState(this.state === 'loading' ? 'loading' : 'idle');
    this.layout();
  }

  /** The level at rest in the model's Game (attempt counter 0) and an empty overlay. A level
   * that cannot be read leaves no scene (this.scene null, level.broken the message). */
  loadScene() {
    const l = this.level;
    this.loadError = null;
    this.loadingScene = true;
    try {
      this.player.load(l.json != null ? { file: l.file, json: l.json } : l.id);
    } finally {
      this.loadingScene = false;
    }
    this.scene = this.loadError ? null : this.player.staticScene;
    this.overlay.setScene(this.scene);
    if (this.loadError) {
      l.broken = this.loadError.message ?? String(this.loadError);
      // The person's player loads the same level first and has reported its error already;
      // say it once (a second report would be a second console error of the same fault).
      if (this.human.game) this.onFatal(this.loadError);
    }
  }

  /** A level file is not in the chooser's list: name it there (marked broken if it is). */
  showInChooser() {
    const sel = $('level-chooser');
    if (!sel) return;
    let opt = sel.querySelector('option[data-watch-file]');
    const l = this.level;
    if (l.file == null) {
      opt?.remove();
      return;
    }
    if (!opt) {
      opt = document.createElement('option');
      opt.dataset.watchFile = '';
      opt.value = '';
      opt.disabled = true;
      sel.prepend(opt);
    }
    opt.textContent = l.broken ? `${l.name} (broken file)` : `${l.name} (file)`;
    opt.selected = true;
  }

  /** Scene sizes for the window: the panel beside the scene(s), or under them when the window
   * is too narrow for both (phones, portrait tablets), the scene then scaled to the width. */
  layout() {
    const app = $('app');
    const split = this.el.split.checked;
    const minCol = split ? 2 * MIN_SPLIT_COL + GAP : MIN_COL;
    const stacked = window.innerWidth - 2 * PAD - PANEL_W - GAP < minCol;
    document.body.classList.toggle('watch-stacked', stacked);
    const width = app.clientWidth - 2 * PAD - (stacked ? 0 : PANEL_W + GAP);
    const height = app.clientHeight - HEADS - 3 * PAD;
    // Stacked: on a phone each scene is as wide as the window (its tools under it); wider, a
    // scene takes about 60% of the height (its tools beside it), so that the panel starts in view.
    const col = stacked
      ? { width, height: Math.max(240, Math.min(height, width < 560 ? width * 1.3 : Math.max(360, 0.62 * height))) }
      : { width: split ? (width - GAP) / 2 : width, height };
    // Beside the scene the panel scrolls within the window; under it, the page scrolls.
    this.el.panel.style.maxHeight = stacked ? '' : `${Math.max(200, app.clientHeight - 2 * PAD)}px`;
    if (split) this.human.layout(col);
    if (this.scene) this.player.layout(col);
    this.overlay.invalidate();
  }

  // ----- controls ---------------------------------------------------------------------

  setState(s) {
    this.state = s;
    const e = this.el;
    e.panel.dataset.state = s;
    const run = this.run;
    const idle = s === 'idle';
    const level = !!this.scene; // nothing to run on a level that could not be read
    e.form.disabled = !idle;
    e.start.disabled = !level || !(idle || s === 'paused');
    e.start.textContent = s === 'paused' ? 'Resume' : 'Start';
    e.pause.disabled = s !== 'running';
    e.step.disabled = !level || !(idle || s === 'paused');
    e.reset.disabled = !level || s === 'loading' || (idle && !run);
    e.json.disabled = !run?.created;
    e.csv.disabled = !run?.finished || run.queue.length > 0;
    e.csv.title = e.csv.disabled ? 'The CSV has TotalAttempts, known when the run is over.' : '';
    e.modelName.textContent = run ? run.model : e.model.value || 'Model';
    this.renderStatus();
  }

  start() {
    if (this.state === 'paused') {
      this.setState('running');
      this.pump();
    } else if (this.state === 'idle') {
      this.begin('running');
    }
  }

  pause() {
    if (this.state !== 'running') return;
    this.setState('paused');
    if (this.run) this.run.pausedAt = performance.now();
  }

  stepOnce() {
    if (this.state === 'idle') {
      if (!this.begin('paused')) return;
    } else if (this.state !== 'paused') {
      return;
    }
    this.run.credits += 1;
    this.pump();
  }

  reset() {
    if (!this.scene) return;
    this.discard();
    this.loadScene();
    this.renderPanel();
    this.setState('idle');
    this.layout();
  }

  /** Forgets the current run (the worker frees its agent). */
  discard() {
    const run = this.run;
    if (!run) return;
    this.run = null;
    this.client.dispose(run.id);
  }

  /** Reads the form and asks the worker for an agent; false (with a message) on bad input. */
  begin(state) {
    if (!this.scene) return false;
    this.hideError();
    const seed = parseSeed(this.el.seed.value);
    if (seed.error) return this.showError(seed.error), false;
    const cfg = parseConfig(this.el.config.value);
    if (cfg.error) return this.showError(cfg.error), false;
    if (this.hasPaths) cfg.config.record_paths = this.el.paths.checked;
    const run = {
      id: ++this.runSeq, level: this.level.name, model: this.el.model.value, seed: seed.seed, config: null,
      created: false, finished: false, inflight: false, credits: 0, queue: [], lines: [], events: [], thinkMs: [],
      actions: [], sims: 0, mainMs: [], playing: null, t0: performance.now(), firstPlacementMs: null, outcome: null,
    };
    this.run = run;
    this.loadScene();
    this.setState(state);
    const level = this.level.json != null ? { file: this.level.file, json: this.level.json } : { id: this.level.id };
    this.client.create(run.id, { level, model: run.model, seed: run.seed, config: JSON.stringify(cfg.config) }).then((m) => {
      if (this.run !== run) return;
      run.created = true;
      run.config = m.config;
      run.sims = m.sims;
      this.policy = m.policy;
      this.overlay.setPolicy(this.usesPolicy(run.model) ? m.policy : null);
      this.renderPanel();
      this.setState(this.state);
      this.pump();
    }, (err) => {
      if (this.run !== run) return;
      this.run = null;
      this.showError(err.message);
      this.setState('idle');
    });
    this.renderPanel();
    return true;
  }

  usesPolicy(model) {
    return this.info.models.find((m) => m.name === model)?.updates ?? false;
  }

  // ----- the event pump ---------------------------------------------------------------

  /** Shows what may be shown now, and asks the worker for the next event when allowed. */
  pump() {
    const run = this.run;
    if (!run?.created) return;
    const wanted = () => this.state === 'running' || run.credits > 0;
    while (run.queue.length && !run.playing && wanted()) {
      if (this.state !== 'running') run.credits -= 1;
      this.show(run, run.queue.shift());
      if (this.run !== run) return;
    }
    if (run.inflight || run.finished || run.queue.length || run.playing || !wanted()) return;
    run.inflight = true;
    this.renderStatus();
    this.client.step(run.id).then((m) => {
      if (this.run !== run) return;
      const t0 = performance.now();
      run.inflight = false;
      m.event = JSON.parse(m.line);
      if (TERMINAL.has(m.event.event)) run.finished = true;
      run.queue.push(m);
      this.pump();
      this.renderStatus();
      // The main thread's own cost of an event (parse, panel, queueing the next request).
      run.mainMs.push(performance.now() - t0);
    }, (err) => {
      if (this.run !== run) return;
      run.inflight = false;
      this.showError(err.message);
      this.setState('error');
    });
  }

  show(run, m) {
    const e = m.event;
    run.lines.push(m.line);
    run.events.push(e);
    run.thinkMs.push(m.ms);
    run.sims = m.sims;
    this.overlay.setPolicy(this.usesPolicy(run.model) ? m.policy : null);
    this.policy = m.policy;
    if (IMAGINED.has(e.event)) {
      this.overlay.addMark(e.event, e);
    } else if (e.event === 'action') {
      this.overlay.addMark('action', e);
      const a = { attempt: e.attempt, tool: e.tool, x: e.x, y: e.y, reward: e.reward, reason: e.reason, agentSolved: e.solved, outcome: 'pending' };
      run.actions.push(a);
      this.play(run, a);
    } else if (TERMINAL.has(e.event)) {
      run.outcome = e.event;
      this.setState('done');
    }
    this.renderPanel();
  }

  /** Places the agent's action in the model's own Game, as a person's click would. */
  play(run, a) {
    const p = this.player;
    if (p.phase !== 'idle') p.toIdle();
    run.playing = a;
    p.selectTool(a.tool);
    p.place(a.x, a.y);
    if (p.phase !== 'running') {
      // The game refused what the agent's checker accepted: the two disagree; say so.
      a.outcome = 'refused';
      run.playing = null;
      this.showError(`The game refused the model's attempt ${a.attempt} (${a.tool} at ${a.x}, ${a.y}).`);
      return;
    }
    a.placedMs = performance.now() - run.t0;
    if (run.firstPlacementMs == null) run.firstPlacementMs = a.placedMs;
  }

  onPlayer(type, d) {
    const run = this.run;
    const a = run?.playing;
    if (!a) return;
    if (type === 'run_end' && d.attempt === a.attempt - 1) {
      a.outcome = d.success ? 'solved' : 'failed';
      a.mismatch = d.success !== a.agentSolved;
      if (a.mismatch) this.showError(`Attempt ${a.attempt}: the game says ${a.outcome}, the model's own run said ${a.agentSolved ? 'solved' : 'failed'}.`);
      this.renderPanel();
      if (d.success) {
        // A solved run stays on screen; if the model goes on anyway (a disagreement), clear it.
        if (!a.agentSolved) setTimeout(() => this.afterAttempt(run, true), this.player.autoResetMs);
        else this.afterAttempt(run, false);
      }
    } else if (type === 'reset' && d.source === 'auto') {
      this.afterAttempt(run, false);
    }
  }

  afterAttempt(run, clear) {
    if (this.run !== run) return;
    if (clear) this.player.toIdle();
    run.playing = null;
    this.pump();
    this.renderStatus();
  }

  // ----- panel ------------------------------------------------------------------------

  renderStatus() {
    const e = this.el, run = this.run;
    const activity = !run ? '' : run.playing ? 'playing' : run.inflight && this.state === 'running' ? 'thinking' : '';
    e.panel.dataset.activity = activity;
    const ready = run ? run.queue.length : 0;
    const label = {
      loading: 'Loading the model…', idle: 'Ready', running: activity === 'playing' ? 'Playing an attempt' : 'Thinking…',
      paused: ready ? `Paused (${ready} event ready)` : 'Paused', done: run?.outcome === 'solved' ? 'Solved' : 'Gave up',
      error: 'Stopped by an error',
    }[this.state];
    e.status.textContent = label;
  }

  renderPanel() {
    const e = this.el, run = this.run;
    const think = run ? run.thinkMs.reduce((s, v) => s + v, 0) : 0;
    e.sims.textContent = run ? String(run.sims) : '0';
    e.think.textContent = `${(think / 1000).toFixed(2)} s`;
    e.events.textContent = run ? String(run.events.length) : '0';
    e.first.textContent = run?.firstPlacementMs != null ? `${(run.firstPlacementMs / 1000).toFixed(2)} s` : '–';
    const tools = this.scene?.tools ?? [];
    const toolNo = (name) => tools.findIndex((t) => t.name === name);
    const swatch = (name) => {
      const s = document.createElement('span');
      s.className = 'swatch';
      s.style.background = TOOL_COLORS[toolNo(name) % TOOL_COLORS.length];
      return s;
    };
    const row = (cells, attrs = {}) => {
      const tr = document.createElement('tr');
      for (const c of cells) {
        const td = document.createElement('td');
        if (c instanceof Node) td.append(c); else td.textContent = c;
        tr.append(td);
      }
      Object.assign(tr.dataset, attrs);
      return tr;
    };
    const toolCell = (name) => {
      const f = document.createDocumentFragment();
      f.append(swatch(name), `Tool ${toolNo(name) + 1}`);
      return f;
    };
    const pbody = e.policy.tBodies[0];
    const pol = run?.created && this.usesPolicy(run.model) ? this.policy : null;
    pbody.replaceChildren(...(pol?.tools ?? []).map((t) => row([
      toolCell(t.tool), `${Math.round(100 * t.weight)}%`, `${fmt(t.mean[0], 0)}, ${fmt(t.mean[1], 0)}`,
      `${fmt(t.sd[0], 0)}, ${fmt(t.sd[1], 0)}`,
    ], { tool: t.tool })));
    e.policy.hidden = !pol;
    const abody = e.attempts.tBodies[0];
    abody.replaceChildren(...(run?.actions ?? []).map((a) => {
      const tr = row([
        String(a.attempt), toolCell(a.tool), `${fmt(a.x)}, ${fmt(a.y)}`, fmt(a.reward, 3), a.outcome + (a.mismatch ? ' (!)' : ''),
      ], { attempt: String(a.attempt), outcome: a.outcome, tool: a.tool, reason: a.reason });
      tr.title = `Why this action: ${REASONS[a.reason] ?? a.reason}`;
      return tr;
    }));
    e.attempts.dataset.count = String(run?.actions.length ?? 0);
    this.setState(this.state);
  }

  showError(msg) {
    this.el.error.textContent = msg;
    this.el.error.hidden = false;
  }

  hideError() {
    this.el.error.hidden = true;
    this.el.error.textContent = '';
  }

  fail(message) {
    this.showError(message);
    if (this.run) this.setState('error');
  }

  // ----- logs -------------------------------------------------------------------------

  baseName() {
    const r = this.run;
    return `vtools_model_${safeName(r.level)}_${safeName(r.model)}_seed${safeName(r.seed)}`;
  }

  document() {
    const r = this.run;
    if (!r?.created) return null;
    return runDocument({ level: r.level, model: r.model, seed: r.seed, config: r.config }, r.lines, {
      outcomes: r.actions.map((a) => ({ attempt: a.attempt, game: a.outcome })),
      think_ms: r.thinkMs.map((v) => Math.round(v * 100) / 100),
    });
  }

  csv() {
    const r = this.run;
    if (!r?.finished || r.queue.length) return null;
    return runCSV({ level: r.level }, r.actions, { solved: r.outcome === 'solved', maxAttempts: r.config.max_attempts });
  }

  downloadJSON() {
    const doc = this.document();
    if (doc) download(`${this.baseName()}.json`, doc, 'application/json');
  }

  downloadCSV() {
    const csv = this.csv();
    if (csv) download(`${this.baseName()}.csv`, csv, 'text/csv');
  }

  /** A seam for tests and debugging. */
  seam() {
    return {
      state: () => this.state,
      lines: () => [...(this.run?.lines ?? [])],
      attempts: () => structuredClone(this.run?.actions ?? []),
      document: () => this.document(),
      csv: () => this.csv(),
      overlay: () => this.overlay.summary(),
      policy: () => structuredClone(this.run?.created ? this.policy : null),
      stats: () => {
        const r = this.run;
        return r && {
          events: r.events.length, sims: r.sims, thinkMs: r.thinkMs.reduce((s, v) => s + v, 0),
          firstPlacementMs: r.firstPlacementMs, queued: r.queue.length, inflight: r.inflight, finished: r.finished,
          outcome: r.outcome, pausedAt: r.pausedAt ?? null, playing: !!r.playing, mainMs: [...r.mainMs],
          overlayMs: [...this.overlay.drawMs],
        };
      },
      loadMs: () => this.info?.loadMs,
      player: this.player,
    };
  }
}
