// What the model thinks, drawn over the model's scene on a second canvas (pointer-events none),
// so the game's own drawing (render.js) is untouched and the overlay redraws only when the
// model does something, not on every animation frame.
//
// Drawn, in world coordinates (px, y up), each tool in its palette colour:
// - the policy: one translucent ellipse per tool at mean +- 1 sd, opacity following the tool's
//   weight (only for models that learn a policy);
// - prior samples (hollow squares), proposals (faint dots) and counterfactual tools imagined
//   after a failed attempt (faint diamonds), each with its imagined reward; marks from before
//   the last real attempt are fainter;
// - the latest imagined action: its tool's outline and the goal objects' trajectories of its
//   noisy simulations (thin lines, when the agent records paths);
// - real attempts: numbered rings.

// Not red, green or blue: those mean goal object, goal region and movable object in the game.
export const TOOL_COLORS = ['#e8891d', '#8b4fc8', '#0f9e9a'];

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
    this.raf = 0;
    this.clear();
    // The scene canvas is resized by the player's layout; follow it.
    this.resizeObserver = new ResizeObserver(() => this.invalidate());
    this.resizeObserver.observe(under);
  }

  setScene(scene) {
    this.scene = scene;
    this.toolIndex = new Map(scene.tools.map((t, i) => [t.name, i]));
    this.clear();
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
    return TOOL_COLORS[(this.toolIndex?.get(tool) ?? 0) % TOOL_COLORS.length];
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
      this.current = { tool: e.tool, x: e.x, y: e.y, paths: e.paths ?? null };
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
    if (!scene) return;
    const k = canvas.width / scene.width;
    const dpr = window.devicePixelRatio || 1;
    const px = dpr / k; // one CSS px in world units
    const world = () => ctx.setTransform(k, 0, 0, -k, 0, scene.height * k);
    world();

    if (this.policy) {
      for (const t of this.policy.tools) {
        const c = this.color(t.tool);
        ctx.beginPath();
        ctx.ellipse(t.mean[0], t.mean[1], Math.max(t.sd[0], px), Math.max(t.sd[1], px), 0, 0, 2 * Math.PI);
        ctx.globalAlpha = 0.08 + 0.32 * t.weight;
        ctx.fillStyle = c;
        ctx.fill();
        ctx.globalAlpha = 0.35 + 0.5 * t.weight;
        ctx.strokeStyle = c;
        ctx.lineWidth = 1.5 * px;
        ctx.stroke();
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
    if (cur?.paths) {
      ctx.strokeStyle = this.color(cur.tool);
      ctx.globalAlpha = 0.6;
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
    if (cur) {
      const tool = scene.tools[this.toolIndex.get(cur.tool)];
      if (tool) {
        ctx.strokeStyle = this.color(cur.tool);
        ctx.lineWidth = 1.5 * px;
        ctx.setLineDash([4 * px, 3 * px]);
        for (const p of tool.polys) {
          polygonPath(ctx, p, cur.x, cur.y);
          ctx.stroke();
        }
        ctx.setLineDash([]);
      }
    }

    const labels = [];
    for (const m of this.marks) {
      const old = m.round < this.round;
      const c = this.color(m.tool);
      ctx.fillStyle = ctx.strokeStyle = c;
      ctx.lineWidth = 1.5 * px;
      if (m.kind === 'action') {
        ctx.globalAlpha = 0.9;
        ctx.beginPath();
        ctx.arc(m.x, m.y, 8 * px, 0, 2 * Math.PI);
        ctx.stroke();
        labels.push({ x: m.x, y: m.y, text: String(m.attempt), color: c, center: true, alpha: 0.9 });
        continue;
      }
      const r = 3.5 * px;
      if (m.kind === 'prior_sample') {
        ctx.globalAlpha = old ? 0.3 : 0.75;
        ctx.strokeRect(m.x - r, m.y - r, 2 * r, 2 * r);
      } else if (m.kind === 'simulated') {
        ctx.globalAlpha = old ? 0.18 : 0.45;
        ctx.beginPath();
        ctx.moveTo(m.x, m.y - 1.3 * r);
        ctx.lineTo(m.x + 1.3 * r, m.y);
        ctx.lineTo(m.x, m.y + 1.3 * r);
        ctx.lineTo(m.x - 1.3 * r, m.y);
        ctx.closePath();
        ctx.fill();
      } else {
        ctx.globalAlpha = old ? 0.15 : 0.4;
        ctx.beginPath();
        ctx.arc(m.x, m.y, r, 0, 2 * Math.PI);
        ctx.fill();
      }
      labels.push({ x: m.x, y: m.y, text: m.reward.toFixed(2), color: c, alpha: old ? 0.3 : 0.8 });
    }
    if (cur) {
      ctx.globalAlpha = 1;
      ctx.strokeStyle = this.color(cur.tool);
      ctx.lineWidth = 2 * px;
      ctx.beginPath();
      ctx.arc(cur.x, cur.y, 6 * px, 0, 2 * Math.PI);
      ctx.stroke();
    }

    // Text upright: back to canvas pixels.
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.font = `${Math.round(10 * dpr)}px system-ui, sans-serif`;
    ctx.textBaseline = 'middle';
    for (const l of labels) {
      const X = l.x * k, Y = (scene.height - l.y) * k;
      ctx.globalAlpha = l.alpha;
      ctx.fillStyle = l.color;
      if (l.center) {
        ctx.textAlign = 'center';
        ctx.fillText(l.text, X, Y);
      } else {
        ctx.textAlign = 'left';
        ctx.fillText(l.text, X + 6 * dpr, Y - 6 * dpr);
      }
    }
    ctx.globalAlpha = 1;
  }

  dispose() {
    this.resizeObserver.disconnect();
    if (this.raf) cancelAnimationFrame(this.raf);
  }
}
