// What the model thinks, drawn over the model's scene on a second canvas (pointer-events none),
// so the game's own drawing (render.js) is untouched and the overlay redraws only when the
// model does something, not on every animation frame.
//
// Drawn, in world coordinates (px, y up), each tool in its palette colour, in layers that the
// panel's checkboxes turn on and off (LAYERS):
// - policy: one ellipse per tool at mean +- 1 sd (outline, a faint fill and the mean as a cross;
//   opacity following the tool's weight; only for models that learn a policy);
// - samples: prior samples (hollow squares), proposals (faint dots) and counterfactual tools
//   imagined after a failed attempt (faint diamonds); marks from before the last real attempt
//   are fainter; the latest imagined action's tool as a dashed outline;
// - paths: the goal objects' trajectories in the noisy simulations of the latest imagined
//   action (thin lines, when the agent records paths);
// - attempts: real attempts as rings, numbered (rings at the same spot drawn concentric, one
//   label for a cluster: "1, 2");
// - rewards: the imagined reward of the few best marks since the last real attempt and of the
//   latest one.
// Labels are 13 CSS px with a white halo, placed so that they do not overlap each other
// (attempt numbers first; a reward label with no free spot is left out).

// Not red, green or blue: those mean goal object, goal region and movable object in the game.
export const TOOL_COLORS = ['#e8891d', '#8b4fc8', '#0f9e9a'];
// The same hues, darker, for text (readable on the white halo).
const TEXT_COLORS = ['#a85a06', '#6a35a3', '#0a6f6c'];

/** The overlay's layers, in the panel's order. */
export const LAYERS = ['policy', 'samples', 'paths', 'attempts', 'rewards'];
/** CSS px of the labels' font. */
export const LABEL_PX = 13;
/** How many reward labels (the best imagined rewards since the last real attempt). */
const BEST_LABELS = 3;

function polygonPath(ctx, points, dx, dy) {
  ctx.beginPath();
  ctx.moveTo(points[0][0] + dx, points[0][1] + dy);
  for (let i = 1; i < points.length; i++) ctx.lineTo(points[i][0] + dx, points[i][1] + dy);
  ctx.closePath();
}

export class AgentOverlay {
  /** @param {HTMLCanvasElement} canvas  the overlay, stacked on `under` (the scene canvas) */
  constructor(canvas, under) {
    this.canvas = canvas;
    this.under = under;
    this.ctx = canvas.getContext('2d');
    this.scene = null;
    this.toolIndex = new Map();
    this.raf = 0;
    this.layers = new Set(LAYERS);
    this.drawn = { labels: [], rings: 0 };
    this.clear();
    // The scene canvas is resized by the player's layout; follow it.
    this.resizeObserver = new ResizeObserver(() => this.invalidate());
    this.resizeObserver.observe(under);
  }

  /** The level's static scene, or null (a level that could not be read: nothing is drawn). */
  setScene(scene) {
    this.scene = scene ?? null;
    this.toolIndex = new Map((scene?.tools ?? []).map((t, i) => [t.name, i]));
    this.clear();
  }

  /** Which layers are drawn (an iterable of LAYERS names). */
  setLayers(names) {
    this.layers = new Set([...names].filter((n) => LAYERS.includes(n)));
    this.invalidate();
  }

  clear() {
    this.drawMs = [];
    this.marks = [];
    this.policy = null;
    this.current = null;
    this.round = 0;
    this.invalidate();
  }

  color(tool) {
    return TOOL_COLORS[(this.toolIndex.get(tool) ?? 0) % TOOL_COLORS.length];
  }

  textColor(tool) {
    return TEXT_COLORS[(this.toolIndex.get(tool) ?? 0) % TEXT_COLORS.length];
  }

  setPolicy(policy) {
    this.policy = policy;
    this.invalidate();
  }

  /** kind: prior_sample | proposal | simulated | action. */
  addMark(kind, e) {
    this.marks.push({ kind, tool: e.tool, x: e.x, y: e.y, reward: e.reward, attempt: e.attempt, round: this.round });
    if (kind === 'action') {
      this.round += 1;
      this.current = null;
    } else {
      this.current = { tool: e.tool, x: e.x, y: e.y, paths: e.paths ?? null, mark: this.marks.length - 1 };
    }
    this.invalidate();
  }

  invalidate() {
    if (!this.raf) this.raf = requestAnimationFrame(() => {
      this.raf = 0;
      const t0 = performance.now();
      this.draw();
      if (this.drawMs.length < 5000) this.drawMs.push(performance.now() - t0);
    });
  }

  /** Numbers the tests read: what is on the overlay now. */
  summary() {
    return {
      marks: this.marks.length,
      ellipses: this.policy ? this.policy.tools.length : 0,
      paths: this.current?.paths?.length ?? 0,
      current: this.current ? { tool: this.current.tool, x: this.current.x, y: this.current.y } : null,
      layers: LAYERS.filter((l) => this.layers.has(l)),
      labelPx: LABEL_PX,
      // The labels drawn: text and box in CSS px of the overlay.
      labels: this.drawn.labels.map((l) => ({ ...l })),
      rings: this.drawn.rings,
    };
  }

  draw() {
    const { canvas, under, scene, ctx } = this;
    if (canvas.width !== under.width || canvas.height !== under.height) {
      canvas.width = under.width;
      canvas.height = under.height;
    }
    canvas.style.width = under.style.width;
    canvas.style.height = under.style.height;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.clearRect(0, 0, canvas.width, canvas.height);
    this.drawn = { labels: [], rings: 0 };
    if (!scene) return;
    const on = (layer) => this.layers.has(layer);
    const k = canvas.width / scene.width;
    const dpr = window.devicePixelRatio || 1;
    const px = dpr / k; // one CSS px in world units
    ctx.setTransform(k, 0, 0, -k, 0, scene.height * k);
    ctx.lineJoin = 'round';

    if (this.policy && on('policy')) {
      for (const t of this.policy.tools) {
        const c = this.color(t.tool);
        ctx.beginPath();
        ctx.ellipse(t.mean[0], t.mean[1], Math.max(t.sd[0], px), Math.max(t.sd[1], px), 0, 0, 2 * Math.PI);
        // Mostly an outline: the scene under it stays readable.
        ctx.globalAlpha = 0.07 * t.weight;
        ctx.fillStyle = c;
        ctx.fill();
        ctx.globalAlpha = 0.3 + 0.55 * t.weight;
        ctx.strokeStyle = c;
        ctx.lineWidth = (1 + t.weight) * px;
        ctx.setLineDash(t.weight < 0.05 ? [4 * px, 4 * px] : []);
        ctx.stroke();
        ctx.setLineDash([]);
        // The mean as a small cross.
        ctx.beginPath();
        ctx.moveTo(t.mean[0] - 5 * px, t.mean[1]);
        ctx.lineTo(t.mean[0] + 5 * px, t.mean[1]);
        ctx.moveTo(t.mean[0], t.mean[1] - 5 * px);
        ctx.lineTo(t.mean[0], t.mean[1] + 5 * px);
        ctx.stroke();
      }
      ctx.globalAlpha = 1;
    }

    const cur = this.current;
    if (cur?.paths && on('paths')) {
      ctx.strokeStyle = this.color(cur.tool);
      ctx.globalAlpha = 0.55;
      ctx.lineWidth = 1.2 * px;
      for (const path of cur.paths) {
        if (path.length < 2) continue;
        ctx.beginPath();
        ctx.moveTo(path[0][0], path[0][1]);
        for (let i = 1; i < path.length; i++) ctx.lineTo(path[i][0], path[i][1]);
        ctx.stroke();
      }
      ctx.globalAlpha = 1;
    }
    if (cur && on('samples')) {
      const tool = scene.tools[this.toolIndex.get(cur.tool)];
      if (tool) {
        ctx.strokeStyle = this.color(cur.tool);
        ctx.globalAlpha = 0.9;
        ctx.lineWidth = 1.5 * px;
        ctx.setLineDash([4 * px, 3 * px]);
        for (const p of tool.polys) {
          polygonPath(ctx, p, cur.x, cur.y);
          ctx.stroke();
        }
        ctx.setLineDash([]);
      }
    }

    const rings = [];
    for (const m of this.marks) {
      if (m.kind === 'action') {
        rings.push(m);
        continue;
      }
      if (!on('samples')) continue;
      const old = m.round < this.round;
      ctx.fillStyle = ctx.strokeStyle = this.color(m.tool);
      ctx.lineWidth = 1.5 * px;
      const r = 3.5 * px;
      if (m.kind === 'prior_sample') {
        ctx.globalAlpha = old ? 0.2 : 0.6;
        ctx.strokeRect(m.x - r, m.y - r, 2 * r, 2 * r);
      } else if (m.kind === 'simulated') {
        ctx.globalAlpha = old ? 0.12 : 0.4;
        ctx.beginPath();
        ctx.moveTo(m.x, m.y - 1.3 * r);
        ctx.lineTo(m.x + 1.3 * r, m.y);
        ctx.lineTo(m.x, m.y + 1.3 * r);
        ctx.lineTo(m.x - 1.3 * r, m.y);
        ctx.closePath();
        ctx.fill();
      } else {
        ctx.globalAlpha = old ? 0.1 : 0.32;
        ctx.beginPath();
        ctx.arc(m.x, m.y, r, 0, 2 * Math.PI);
        ctx.fill();
      }
    }
    if (cur && on('samples')) {
      ctx.globalAlpha = 1;
      ctx.strokeStyle = this.color(cur.tool);
      ctx.lineWidth = 2 * px;
      ctx.beginPath();
      ctx.arc(cur.x, cur.y, 6 * px, 0, 2 * Math.PI);
      ctx.stroke();
    }

    // Labels, in canvas pixels (text upright): attempt numbers first, then rewards.
    const labels = [];
    const toCanvas = (x, y) => [x * k, (scene.height - y) * k];
    if (on('attempts') && rings.length) {
      // Rings within 12 CSS px of each other form a cluster with one label ("1, 2"); rings at
      // (nearly) the same spot are drawn concentric, each a little larger.
      const near = 12 * px, same = 3 * px;
      const clusters = [];
      for (const m of rings) {
        const c = clusters.find((q) => q.some((o) => Math.hypot(o.x - m.x, o.y - m.y) < near));
        if (c) c.push(m); else clusters.push([m]);
      }
      ctx.lineWidth = 2 * px;
      for (const c of clusters) {
        let outer = 0;
        c.forEach((m, i) => {
          const stacked = c.slice(0, i).filter((o) => Math.hypot(o.x - m.x, o.y - m.y) < same).length;
          const r = (8 + 3.5 * stacked) * px;
          outer = Math.max(outer, r / px + Math.hypot(m.x - c[0].x, m.y - c[0].y) / px);
          ctx.globalAlpha = 1;
          ctx.strokeStyle = '#fff';
          ctx.lineWidth = 4 * px;
          ctx.beginPath();
          ctx.arc(m.x, m.y, r, 0, 2 * Math.PI);
          ctx.stroke();
          ctx.strokeStyle = this.color(m.tool);
          ctx.lineWidth = 2 * px;
          ctx.stroke();
          this.drawn.rings += 1;
        });
        const [X, Y] = toCanvas(c[0].x, c[0].y);
        labels.push({ X, Y, gap: outer + 3, text: c.map((m) => m.attempt).join(', '), color: this.textColor(c.at(-1).tool), must: true, weight: 700 });
      }
    }
    if (on('rewards')) {
      // The best few imagined rewards since the last real attempt, and the latest one.
      const recent = this.marks.map((m, i) => ({ m, i })).filter(({ m }) => m.kind !== 'action' && m.round === this.round && Number.isFinite(m.reward));
      const best = [...recent].sort((a, b) => b.m.reward - a.m.reward || b.i - a.i).slice(0, BEST_LABELS);
      const pick = new Set(best.map((b) => b.i));
      if (cur?.mark != null && Number.isFinite(this.marks[cur.mark]?.reward)) pick.add(cur.mark);
      for (const i of [...pick].sort((a, b) => (b === cur?.mark) - (a === cur?.mark) || this.marks[b].reward - this.marks[a].reward)) {
        const m = this.marks[i];
        const [X, Y] = toCanvas(m.x, m.y);
        labels.push({ X, Y, gap: 7, text: m.reward.toFixed(2), color: this.textColor(m.tool), must: false, weight: 600 });
      }
    }
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.globalAlpha = 1;
    ctx.textBaseline = 'middle';
    ctx.textAlign = 'left';
    ctx.lineJoin = 'round';
    const placed = [];
    const font = (w) => `${w} ${Math.round(LABEL_PX * dpr)}px system-ui, sans-serif`;
    const h = LABEL_PX * dpr + 2 * dpr;
    for (const l of labels) {
      ctx.font = font(l.weight);
      const w = ctx.measureText(l.text).width + 2 * dpr;
      const g = l.gap * dpr;
      // Candidate boxes (left, top): right-above, right-below, left-above, left-below, above, below.
      const cands = [
        [l.X + g * 0.7, l.Y - g * 0.7 - h], [l.X + g * 0.7, l.Y + g * 0.7], [l.X - g * 0.7 - w, l.Y - g * 0.7 - h],
        [l.X - g * 0.7 - w, l.Y + g * 0.7], [l.X - w / 2, l.Y - g - h], [l.X - w / 2, l.Y + g],
      ].map(([x, y]) => [Math.min(Math.max(x, 0), canvas.width - w), Math.min(Math.max(y, 0), canvas.height - h)]);
      const free = ([x, y]) => placed.every((b) => x + w <= b[0] || b[0] + b[2] <= x || y + h <= b[1] || b[1] + b[3] <= y);
      const spot = cands.find(free) ?? (l.must ? cands[0] : null);
      if (!spot) continue;
      placed.push([spot[0], spot[1], w, h]);
      const tx = spot[0] + dpr, ty = spot[1] + h / 2;
      ctx.strokeStyle = '#fff';
      ctx.lineWidth = 3 * dpr;
      ctx.strokeText(l.text, tx, ty);
      ctx.fillStyle = l.color;
      ctx.fillText(l.text, tx, ty);
      this.drawn.labels.push({ text: l.text, x: spot[0] / dpr, y: spot[1] / dpr, w: w / dpr, h: h / dpr });
    }
  }

  dispose() {
    this.resizeObserver.disconnect();
    if (this.raf) cancelAnimationFrame(this.raf);
  }
}
