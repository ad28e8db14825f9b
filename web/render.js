// Canvas drawing of a scene description (see src/scene.rs). World coordinates are px with y up
// and the origin at the bottom-left; the only y-flip of the page is the transform set here.

// The level files name their colours; these are the shades drawn for them (close to the
// authors' pygame colours, slightly softened for long sessions).
export const PALETTE = {
  black: '#161616',
  blue: '#2b5fd9',
  red: '#e2332b',
  green: '#34b34a',
  grey: '#b9b9b9',
  gray: '#b9b9b9',
  white: '#ffffff',
  purple: '#8b4fc8',
  yellow: '#e8c21e',
  orange: '#ee8a1d',
};

export function cssColor(name) {
  if (!name) return null;
  return PALETTE[name.toLowerCase()] ?? name;
}

// Goal regions are drawn translucent over the background, as in the authors' viewer.
const REGION_ALPHA = 0.5;

function polygonPath(ctx, points) {
  ctx.beginPath();
  ctx.moveTo(points[0][0], points[0][1]);
  for (let i = 1; i < points.length; i++) ctx.lineTo(points[i][0], points[i][1]);
  ctx.closePath();
}

function shapePath(ctx, s) {
  if (s.type === 'circle') {
    ctx.beginPath();
    ctx.arc(s.center[0], s.center[1], s.radius, 0, Math.PI * 2);
  } else {
    polygonPath(ctx, s.points);
  }
}

/** Lighter shade of a #rrggbb colour (for the marks that show a ball's rotation). */
function lighten(hex, amt) {
  const m = /^#([0-9a-f]{6})$/i.exec(hex);
  if (!m) return 'rgba(255,255,255,0.6)';
  const v = parseInt(m[1], 16);
  const ch = (s) => Math.round(255 - (255 - ((v >> s) & 255)) * (1 - amt));
  return `rgb(${ch(16)},${ch(8)},${ch(0)})`;
}

function drawBallMarks(ctx, s, color) {
  // Five short marks near the rim, like the authors' viewer, so rolling is visible.
  ctx.fillStyle = lighten(color, 0.55);
  const r = s.radius;
  for (let k = 0; k < 5; k++) {
    const a = (k * 2 * Math.PI) / 5;
    ctx.beginPath();
    ctx.arc(s.center[0] + 0.68 * r * Math.cos(a), s.center[1] + 0.68 * r * Math.sin(a), Math.max(1.2, 0.09 * r), 0,
      Math.PI * 2);
    ctx.fill();
  }
}

export class SceneView {
  /** @param {HTMLCanvasElement} canvas */
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d', { alpha: false });
    this.scene = null;
    this.cssSize = 0;
    this.dpr = 1;
  }

  setScene(scene) {
    this.scene = scene;
  }

  /** Sizes the canvas to `cssSize` CSS px (square scenes; otherwise scaled by width) with a
   * backing store at the device pixel ratio, so lines stay sharp on high-DPI screens. */
  resize(cssSize, dpr = window.devicePixelRatio || 1) {
    const s = this.scene;
    const w = cssSize, h = s ? (cssSize * s.height) / s.width : cssSize;
    this.cssSize = cssSize;
    this.dpr = dpr;
    this.canvas.style.width = `${w}px`;
    this.canvas.style.height = `${h}px`;
    this.canvas.width = Math.round(w * dpr);
    this.canvas.height = Math.round(h * dpr);
  }

  /** Device pixels per world unit. */
  get scale() {
    return this.scene ? this.canvas.width / this.scene.width : 1;
  }

  /** Draws the scene with dynamic bodies at `poses` (x, y, angle per body) and an optional
   * ghost `{polys, x, y, valid}`. */
  draw(poses, ghost) {
    const { ctx, scene } = this;
    if (!scene) return;
    const k = this.scale;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = cssColor(scene.background) ?? '#fff';
    ctx.fillRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.setTransform(k, 0, 0, -k, 0, scene.height * k);

    for (const b of scene.blocks) {
      ctx.fillStyle = cssColor(b.color);
      polygonPath(ctx, b.points);
      ctx.fill();
    }
    for (const o of scene.objects) this.drawObject(o, poses);
    if (ghost) this.drawGhost(ghost);
  }

  drawObject(o, poses) {
    const ctx = this.ctx;
    ctx.save();
    if (o.body != null && poses && poses.length >= 3 * o.body + 3) {
      ctx.translate(poses[3 * o.body], poses[3 * o.body + 1]);
      ctx.rotate(poses[3 * o.body + 2]);
    } else if (o.dynamic) {
      ctx.translate(o.pose[0], o.pose[1]);
      ctx.rotate(o.pose[2]);
    }
    if (o.region && o.region_color) {
      ctx.globalAlpha = REGION_ALPHA;
      ctx.fillStyle = cssColor(o.region_color);
      polygonPath(ctx, o.region);
      ctx.fill();
      ctx.globalAlpha = 1;
    }
    if (o.color) {
      const fill = cssColor(o.color);
      ctx.fillStyle = fill;
      // Container walls are thick lines: the same wall quads the physics uses, which share
      // their corners, so they read as one stroke. A hairline outline in the fill colour
      // closes the anti-aliasing seams between touching polygons (compounds, tables of
      // several pieces).
      ctx.strokeStyle = fill;
      ctx.lineWidth = 0.8 / this.scale;
      for (const s of o.shapes) {
        shapePath(ctx, s);
        ctx.fill();
        if (s.type === 'circle') {
          if (o.dynamic) drawBallMarks(ctx, s, fill);
        } else {
          ctx.stroke();
        }
      }
    }
    ctx.restore();
  }

  drawGhost({ polys, x, y, valid }) {
    const ctx = this.ctx;
    ctx.save();
    ctx.translate(x, y);
    ctx.globalAlpha = valid ? 0.55 : 0.4;
    ctx.fillStyle = valid ? PALETTE.blue : '#d23b3b';
    for (const p of polys) {
      polygonPath(ctx, p);
      ctx.fill();
    }
    ctx.globalAlpha = 1;
    ctx.lineWidth = 1.5;
    ctx.strokeStyle = valid ? PALETTE.blue : '#b01e1e';
    if (!valid) ctx.setLineDash([4, 3]);
    for (const p of polys) {
      polygonPath(ctx, p);
      ctx.stroke();
    }
    ctx.restore();
  }
}

/** Draws a tool for the palette: `polys` relative to the placement point, which sits at the
 * tile's centre; `worldSize` world units across the tile, so tools keep the scene's scale. */
export function drawToolTile(canvas, polys, worldSize, cssSize, dpr, { selected, disabled, color = null }) {
  canvas.style.width = `${cssSize}px`;
  canvas.style.height = `${cssSize}px`;
  canvas.width = Math.round(cssSize * dpr);
  canvas.height = Math.round(cssSize * dpr);
  const ctx = canvas.getContext('2d');
  const k = canvas.width / worldSize;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  ctx.setTransform(k, 0, 0, -k, canvas.width / 2, canvas.height / 2);
  // `color`: the watch mode's per-tool colours (faded when disabled); else the game's blue.
  ctx.globalAlpha = color && disabled && !selected ? 0.45 : 1;
  ctx.fillStyle = ctx.strokeStyle = color ?? (disabled && !selected ? '#9fb3e3' : PALETTE.blue);
  ctx.lineWidth = 0.8 / k;
  for (const p of polys) {
    polygonPath(ctx, p);
    ctx.fill();
    ctx.stroke(); // closes the seams between a tool's pieces
  }
}

/** The world size of a palette tile: room for the largest tool with a margin (the authors'
 * palette used 90 px tiles; a larger tool widens them all). */
export function toolTileWorldSize(tools) {
  let extent = 0;
  for (const t of tools) for (const p of t.polys) for (const [x, y] of p) extent = Math.max(extent, Math.abs(x), Math.abs(y));
  return Math.max(90, Math.ceil(2 * extent + 10));
}
