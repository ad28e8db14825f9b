// One level on screen: the palette, the ghost, placing, the run at real-time speed and its
// result. Owns the wasm `Game` handle of the level (freed on unload). Used by free play and
// by the experiment, which listen to its events to log.
//
// Timing: physics advances in wasm one tick at a time (0.1 s of level time = 11 physics
// steps). The display clock runs at real time (times `speed`); on each animation frame the
// ticks the clock has reached are computed, and the bodies are drawn at the clock's moment
// by interpolating the per-step poses of the current tick, so motion is smooth at any
// refresh rate and the result appears when the clock reaches the tick where the goal held.

import { SceneView, drawToolTile, toolTileWorldSize } from './render.js';
import { PointerInput } from './input.js';

const MAX_FRAME_DT = 0.1; // s; a stalled or hidden tab resumes instead of jumping ahead
const MAX_TICKS_PER_FRAME = 400; // bounds one frame's work at high test speeds

// "Tap" on touch screens, "click" elsewhere.
const VERB = typeof matchMedia === 'function' && matchMedia('(pointer: coarse)').matches ? 'Tap' : 'Click';

const FRIENDLY = {
  object: 'It would overlap an object.',
  'goal region': 'It would overlap the goal.',
  'container interior': 'It cannot go inside a container.',
  'forbidden region': 'Tools cannot be placed in grey areas.',
  outside: 'Place the tool inside the scene.',
};

export class LevelPlayer {
  /**
   * @param {object} wasm  the module: { Game }
   * @param {object} el    elements: canvas, stage, banner, tip, tools, reset, attempts, goalText
   * @param {object} opts  speed, autoResetMs, lockOnSolve, onEvent(type, detail), onFatal(err),
   *   interactive (false: no pointer or keys, for the model's side of watch.js; `el.reset` may
   *   then be null), toolColors (palette tile colours by tool index; default the game's blue)
   */
  constructor(wasm, el, opts = {}) {
    this.wasm = wasm;
    this.el = el;
    this.speed = opts.speed ?? 1;
    this.autoResetMs = opts.autoResetMs ?? 1500;
    this.lockOnSolve = opts.lockOnSolve ?? false;
    this.onEvent = opts.onEvent ?? (() => {});
    this.onFatal = opts.onFatal ?? ((e) => { throw e; });
    this.fixedScale = opts.fixedScale ?? null;
    this.toolColors = opts.toolColors ?? null;
    this.interactive = opts.interactive !== false;
    this.view = new SceneView(el.canvas);
    this.game = null;
    this.scene = null;
    this.tool = null;
    this.ghost = null;
    this.phase = 'idle';
    this.attempts = 0;
    this.locked = false;
    this.stats = { work: [], intervals: [] };
    this.raf = 0;
    this.lastNow = null;
    this.resetTimer = 0;
    this.keyHandler = (e) => this.key(e);
    if (this.interactive) {
      this.input = new PointerInput(el.canvas, () => this.scene ?? { width: 600, height: 600 }, {
        move: (x, y) => this.hover(x, y),
        leave: () => this.unhover(),
        place: (x, y) => this.place(x, y),
      });
      el.reset.addEventListener('click', () => this.reset('button'));
      window.addEventListener('keydown', this.keyHandler);
    }
    this.frameFn = (now) => this.frame(now);
  }

  guard(fn) {
    try {
      return fn();
    } catch (e) {
      this.stop();
      this.onFatal(e);
      return undefined;
    }
  }

  /** Shows level `id` (a built-in id, or `{file, json}` for a level file's text); a level that
   * cannot be read is reported through onFatal with the parser's message (file, field). */
  load(id, { attempts = 0, locked = false } = {}) {
    this.guard(() => {
      this.unload();
      this.game = typeof id === 'string' ? new this.wasm.Game(id) : this.wasm.Game.fromJson(id.file, id.json);
      this.scene = this.game.scene();
      this.staticScene = this.scene;
      this.tickS = this.game.tickSeconds;
      this.stepsPerTick = this.game.stepsPerTick;
      this.view.setScene(this.scene);
      this.attempts = attempts;
      this.locked = locked;
      this.tool = null;
      this.ghost = null;
      this.setPhase('idle');
      this.restFrame = this.game.frame();
      this.buildPalette();
      if (locked) this.hint(this.lockOnSolve ? 'Solved! Press Next to continue.' : '');
      this.el.goalText.textContent = this.scene.success_text || 'Get the red object into the green goal';
      this.el.canvas.dataset.level = this.scene.id;
      this.updateCounters();
      this.layout();
      this.dirty = true;
      this.start();
    });
  }

  /** Ends a run that is still going because the player moves on (Next, another level): its
   * outcome is computed to the end and reported with end = 'left'. */
  abandon() {
    if (this.phase !== 'running' || !this.current || !this.game) return;
    const out = this.guard(() => this.game.finish());
    if (out) this.onEvent('run_end', { ...this.current, end: 'left', success: out.status === 'solved', levelTime: out.time_s });
    this.current = null;
    this.phase = 'idle';
  }

  unload() {
    this.abandon();
    clearTimeout(this.resetTimer);
    this.stop();
    if (this.game) {
      this.game.free();
      this.game = null;
    }
  }

  dispose() {
    this.unload();
    this.input?.dispose();
    window.removeEventListener('keydown', this.keyHandler);
  }

  // ----- layout -----------------------------------------------------------------------

  /** Fits scene and palette into `box` ({width, height} CSS px). Returns the scene size. */
  layout(box) {
    if (!this.scene) return 0;
    const b = box ?? this.lastBox ?? { width: 600, height: 600 };
    this.lastBox = b;
    const tileWorld = toolTileWorldSize(this.scene.tools);
    const gap = 16; // between scene and palette (style.css)
    const tileChrome = 12; // a tile button's padding and border (style.css)
    const tileFrac = tileWorld / this.scene.width;
    const wide = b.width >= b.height * 0.95;
    let size;
    if (this.fixedScale) {
      size = this.scene.width * this.fixedScale;
    } else if (wide) {
      size = Math.min(b.height, (b.width - gap - tileChrome) / (1 + tileFrac));
    } else {
      size = Math.min(b.width, (b.height - gap - tileChrome) / (1 + tileFrac));
    }
    size = Math.max(120, Math.floor(size));
    this.el.stage.closest('#game, .watch-game')?.classList.toggle('narrow', !wide);
    this.view.resize(size);
    this.tileCss = Math.floor((size * tileWorld) / this.scene.width);
    if (!wide) {
      // Under the scene the three tiles share its width (10 px gaps, style.css), so a level
      // with large tools does not widen the page past a phone's screen.
      this.tileCss = Math.max(24, Math.min(this.tileCss, Math.floor((size - 2 * 10) / 3 - tileChrome)));
    }
    this.tileWorld = tileWorld;
    // The palette column is as wide as a tile, so Reset and the hint line up under the tools;
    // under the scene, the palette row is as wide as the scene (Reset wraps below if need be).
    this.el.tools.parentElement.style.width = wide ? `${this.tileCss + tileChrome}px` : `${size}px`;
    this.drawPalette();
    this.dirty = true;
    return size;
  }

  buildPalette() {
    const box = this.el.tools;
    box.replaceChildren();
    this.tiles = new Map();
    this.scene.tools.forEach((t, i) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.className = 'tool';
      b.dataset.tool = t.name;
      b.setAttribute('aria-label', `Tool ${i + 1}`);
      b.setAttribute('aria-pressed', 'false');
      b.title = `Tool ${i + 1} (key ${i + 1})`;
      const c = document.createElement('canvas');
      b.append(c);
      if (this.interactive) b.addEventListener('click', () => this.selectTool(this.tool === t.name ? null : t.name));
      else b.tabIndex = -1;
      box.append(b);
      this.tiles.set(t.name, { button: b, canvas: c, polys: t.polys });
    });
  }

  drawPalette() {
    if (!this.tiles) return;
    const dpr = window.devicePixelRatio || 1;
    const busy = this.phase !== 'idle' || this.locked;
    for (const [name, t] of this.tiles) {
      const selected = this.tool === name;
      t.button.classList.toggle('selected', selected);
      t.button.setAttribute('aria-pressed', String(selected));
      t.button.disabled = busy;
      const color = this.toolColors?.[this.scene.tools.findIndex((x) => x.name === name) % this.toolColors.length];
      drawToolTile(t.canvas, t.polys, this.tileWorld, this.tileCss, dpr, { selected, disabled: busy, color });
    }
  }

  // ----- interaction ------------------------------------------------------------------

  key(e) {
    if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement ||
      e.target instanceof HTMLTextAreaElement || e.altKey || e.ctrlKey || e.metaKey) return;
    if (!this.scene || this.el.stage.offsetParent === null) return;
    const n = Number(e.key);
    if (n >= 1 && n <= this.scene.tools.length) {
      const name = this.scene.tools[n - 1].name;
      this.selectTool(this.tool === name ? null : name);
    } else if (e.key === 'Escape') {
      this.selectTool(null);
    } else if (e.key === 'r' || e.key === 'R') {
      this.reset('key');
    }
  }

  selectTool(name) {
    if (this.phase !== 'idle' || this.locked) return;
    const prev = this.tool;
    if (prev === name) return;
    this.tool = name;
    if (prev) this.onEvent('tool_deselect', { tool: prev });
    if (name) this.onEvent('tool_select', { tool: name });
    this.el.stage.dataset.tool = name ?? '';
    if (!name) this.unhover();
    else if (this.ghost) this.hover(this.ghost.x, this.ghost.y);
    this.hint(name ? `${VERB} in the scene to place the tool.` : `Choose a tool, then ${VERB.toLowerCase()} in the scene to place it.`);
    this.drawPalette();
  }

  hover(x, y) {
    this.lastPointer = { x, y };
    if (!this.tool || this.phase !== 'idle' || this.locked) return;
    const r = this.guard(() => this.game.check(this.tool, x, y));
    if (!r) return;
    this.ghost = { polys: this.tiles.get(this.tool).polys, x, y, valid: r.valid, what: r.what };
    // A refusal's tip is about the place it was refused at: gone once the pointer is somewhere valid.
    if (r.valid) this.hideTip();
    this.el.canvas.dataset.ghost = r.valid ? 'valid' : 'invalid';
    this.el.canvas.style.cursor = r.valid ? 'crosshair' : 'not-allowed';
    this.dirty = true;
  }

  unhover() {
    this.lastPointer = null;
    if (this.ghost) this.dirty = true;
    this.ghost = null;
    this.el.canvas.dataset.ghost = 'none';
    this.el.canvas.style.cursor = '';
  }

  place(x, y) {
    if (this.locked || this.phase !== 'idle') return;
    if (!this.tool) {
      this.flashTip('Choose a tool first (the blue shapes on the side).');
      return;
    }
    const tool = this.tool;
    const r = this.guard(() => this.game.place(tool, x, y));
    if (!r) return;
    if (!r.valid) {
      // Refused: nothing changes and nothing is logged; tell the player why.
      this.hover(x, y);
      this.flashTip(FRIENDLY[r.what] ?? 'The tool cannot be placed there.');
      this.el.stage.dataset.refusals = String(Number(this.el.stage.dataset.refusals ?? 0) + 1);
      return;
    }
    const attempt = this.attempts;
    this.attempts += 1;
    this.current = { tool, x, y, attempt };
    this.ghost = null;
    this.el.canvas.dataset.ghost = 'none';
    this.el.canvas.style.cursor = '';
    this.scene = this.game.scene(); // now with the placed tool
    this.view.setScene(this.scene);
    this.clock = 0;
    this.simTime = 0;
    this.prevFrame = this.game.frame();
    this.steps = null;
    this.endPhase = null;
    this.hideTip();
    this.setPhase('running');
    this.updateCounters();
    this.hint('Watch what happens. Press Reset to stop and try again.');
    this.onEvent('placed', { tool, x, y, attempt });
    this.dirty = true;
  }

  /** Stops a run (its outcome is still computed and reported) or clears a finished one. */
  reset(source = 'button') {
    if (!this.game || this.phase === 'idle') return;
    if (this.locked && this.phase === 'solved') return;
    clearTimeout(this.resetTimer);
    // A run stopped before its end: its outcome is computed to the end all the same, so the
    // row records what the placement does (the player just did not watch it).
    const wasRunning = this.phase === 'running';
    if (wasRunning && this.current) {
      const out = this.guard(() => this.game.finish());
      if (!out) return;
      this.onEvent('run_end', { ...this.current, end: 'reset', success: out.status === 'solved', levelTime: out.time_s });
    }
    this.onEvent('reset', { source, during: wasRunning ? 'run' : this.phase, tool: this.current?.tool ?? '' });
    this.toIdle();
  }

  toIdle() {
    this.guard(() => this.game.reset());
    this.scene = this.staticScene;
    this.view.setScene(this.scene);
    this.current = null;
    this.steps = null;
    this.setPhase('idle');
    this.hint(this.tool ? `${VERB} in the scene to place the tool.` : `Choose a tool, then ${VERB.toLowerCase()} in the scene to place it.`);
    if (this.lastPointer && this.tool) this.hover(this.lastPointer.x, this.lastPointer.y);
    this.dirty = true;
  }

  setPhase(p) {
    this.phase = p;
    this.el.stage.dataset.phase = p;
    if (this.el.reset) this.el.reset.disabled = p === 'idle' || (this.locked && p === 'solved');
    const banner = this.el.banner;
    if (p === 'solved') {
      banner.textContent = 'Success!';
      banner.className = 'banner success';
      banner.hidden = false;
    } else if (p === 'failed') {
      banner.textContent = 'Not quite. Try again!';
      banner.className = 'banner failed';
      banner.hidden = false;
    } else {
      banner.hidden = true;
    }
    this.drawPalette();
  }

  /** Disables placing (the experiment's level is done). */
  lock() {
    this.locked = true;
    this.tool = null;
    this.ghost = null;
    this.el.stage.dataset.tool = '';
    this.setPhase(this.phase);
  }

  updateCounters() {
    this.el.attempts.textContent = String(this.attempts);
    this.el.stage.dataset.attempts = String(this.attempts);
  }

  hint(text) {
    if (this.el.hint) this.el.hint.textContent = text;
  }

  flashTip(text) {
    const tip = this.el.tip;
    tip.textContent = text;
    tip.hidden = false;
    clearTimeout(this.tipTimer);
    this.tipTimer = setTimeout(() => this.hideTip(), 2200);
  }

  hideTip() {
    clearTimeout(this.tipTimer);
    this.el.tip.hidden = true;
  }

  // ----- the animation loop -----------------------------------------------------------

  start() {
    if (!this.raf) {
      this.lastNow = null;
      this.raf = requestAnimationFrame(this.frameFn);
    }
  }

  stop() {
    if (this.raf) cancelAnimationFrame(this.raf);
    this.raf = 0;
  }

  frame(now) {
    this.raf = requestAnimationFrame(this.frameFn);
    const t0 = performance.now();
    const dt = this.lastNow == null ? 0 : Math.min((now - this.lastNow) / 1000, MAX_FRAME_DT);
    if (this.lastNow != null) record(this.stats.intervals, now - this.lastNow);
    this.lastNow = now;
    this.guard(() => this.advance(dt));
    if (this.dirty || this.phase === 'running') {
      this.view.draw(this.poses(), this.ghost);
      this.dirty = false;
      if (this.phase === 'running') record(this.stats.work, performance.now() - t0);
    }
  }

  advance(dt) {
    if (this.phase !== 'running') return;
    this.clock += dt * this.speed;
    let n = 0;
    while (!this.endPhase && this.clock > this.simTime && n < MAX_TICKS_PER_FRAME) {
      this.prevFrame = this.steps ? this.steps.subarray(this.steps.length - this.restFrameLen()) : this.prevFrame;
      const st = this.game.tick();
      this.steps = this.game.stepFrames();
      this.simTime = st.ticks * this.tickS;
      n++;
      if (st.phase !== 'running') {
        this.endPhase = st.phase;
        this.endTime = st.time;
      }
    }
    if (this.endPhase && this.clock >= this.simTime) {
      this.clock = this.simTime;
      this.finishRun();
    }
  }

  restFrameLen() {
    return 3 * this.scene.bodies;
  }

  /** The poses at the display clock: between the previous tick's end and this tick's steps. */
  poses() {
    if (this.phase === 'idle' || !this.steps) return this.phase === 'idle' ? this.restFrame : this.prevFrame;
    const len = this.restFrameLen();
    const spt = this.stepsPerTick;
    const f = Math.min(1, Math.max(0, 1 - (this.simTime - this.clock) / this.tickS));
    const u = f * spt;
    const i = Math.min(spt - 1, Math.floor(u));
    const frac = Math.min(1, u - i);
    const a = i === 0 ? this.prevFrame : this.steps.subarray((i - 1) * len, i * len);
    const b = this.steps.subarray(i * len, (i + 1) * len);
    const out = this.scratch?.length === len ? this.scratch : (this.scratch = new Float32Array(len));
    for (let k = 0; k < len; k++) out[k] = a[k] + (b[k] - a[k]) * frac;
    return out;
  }

  finishRun() {
    const end = this.endPhase;
    this.setPhase(end);
    this.dirty = true;
    const cur = this.current;
    this.onEvent('run_end', { ...cur, end, success: end === 'solved', levelTime: this.endTime });
    if (end === 'solved') {
      this.hint(this.lockOnSolve ? 'Solved! Press Next to continue.' : 'Solved! Press Reset to play again.');
      if (this.lockOnSolve) this.lock();
    } else {
      this.hint('Not solved. The level resets for another try.');
      if (this.autoResetMs >= 0) {
        this.resetTimer = setTimeout(() => {
          if (this.phase !== 'failed') return;
          this.onEvent('reset', { source: 'auto', during: 'failed', tool: this.current?.tool ?? '' });
          this.toIdle();
        }, this.autoResetMs);
      }
    }
  }
}

function record(buf, v) {
  buf.push(v);
  if (buf.length > 4000) buf.splice(0, buf.length - 4000);
}
