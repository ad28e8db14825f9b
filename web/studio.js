// The level studio (`?edit=1`, `&level=ID` or `&levelUrl=URL` to start from a level): a canvas
// editor for level files in the authors' JSON schema, drawn by the game's own renderer
// (render.js). Every edit re-serialises the file and validates it with the crate's parser
// (wasm `validateLevel`); an invalid file names the object and field, is highlighted, and cannot
// be exported. Play and Watch open the edited file in free play and in the model's view; the
// solution map runs every tool at every point of the grid in Web Workers (studio-worker.js,
// the crate's `grid::chunk`, the same points and rule as `vtools grid`).
//
// The document is the parsed file itself (plain objects in file order), so that what is not
// edited is exported as it was read; new keys go where the shipped files put them.

import { SceneView, PALETTE, cssColor, drawToolTile, toolTileWorldSize } from './render.js';
import { clientToWorld } from './input.js';
import { fetchLevelFile } from './levelfile.js';

const STORE_KEY = 'vtools:studio';
const TRY_PREFIX = 'vtools:studio:try:'; // the levels of Play and Watch tabs
const TRY_PATH = 'studio-level/'; // their levelUrl (answered from localStorage, see hook)
const UNDO_LIMIT = 300;
const HANDLE_CSS = 9; // px: the resize, rotate and vertex handles
const CHUNK = 24; // grid points per worker message
// The order the shipped files write an object's keys in; a key an edit adds goes to its place.
const KEY_ORDER = ['name', 'type', 'color', 'density', 'friction', 'elasticity', 'velocity', 'position', 'radius',
  'vertices', 'polys', 'points', 'width', 'innerColor', 'outerColor'];
const GOAL_TYPES = ['SpecificInGoal', 'ManyInGoal', 'AnyInGoal', 'SpecificTouch'];
const PLACED = 'PLACED';
const WARN_COLOR = '#d97000'; // warnings on the scene and in the lists (errors: red)

const BASIC_TOOLS = {
  obj1: [[[-30, -15], [-30, 15], [30, 15], [0, -15]]],
  obj2: [[[-20, 0], [0, 20], [20, 0], [0, -20]]],
  obj3: [[[-40, -5], [-40, 5], [40, 5], [40, -5]]],
};
const TOOL_PRESETS = {
  'bar 80 x 10': [[[-40, -5], [-40, 5], [40, 5], [40, -5]]],
  'block 40 x 40': [[[-20, -20], [-20, 20], [20, 20], [20, -20]]],
  'triangle 60 x 40': [[[-30, -20], [0, 20], [30, -20]]],
  'diamond 40 x 40': [[[-20, 0], [0, 20], [20, 0], [0, -20]]],
  'L (compound) 60 x 60': [[[-30, -30], [-30, 30], [-15, 30], [-15, -30]], [[-15, -30], [-15, -15], [30, -15], [30, -30]]],
  'hook (compound) 60 x 50': [[[-30, -25], [-30, 25], [-20, 25], [-20, -25]], [[-20, 15], [-20, 25], [30, 25], [30, 15]],
    [[20, 0], [20, 15], [30, 15], [30, 0]]],
};

/** The file a blank studio starts from: walls, a red ball, a green goal and Basic's tools. */
export function blankLevel() {
  const wall = (x0, y0, x1, y1) => ({ type: 'Poly', color: 'black', density: 0, vertices: [[x0, y0], [x0, y1], [x1, y1], [x1, y0]] });
  return {
    world: {
      dims: [600, 600], bts: 0.01, gravity: 200,
      defaults: { density: 1, friction: 0.5, elasticity: 0.5, color: 'black', bk_color: 'white' },
      objects: {
        _LeftWall: wall(-1, -1, 1, 601), _BottomWall: wall(-1, -1, 601, 1),
        _RightWall: wall(599, -1, 601, 601), _TopWall: wall(-1, 599, 601, 601),
        Ball: { type: 'Ball', color: 'red', density: 1, position: [100, 400], radius: 15 },
        Goal: { type: 'Goal', color: 'green', density: 0, vertices: [[450, 1], [450, 60], [560, 60], [560, 1]] },
      },
      blocks: {}, constraints: {},
      gcond: { type: 'SpecificInGoal', goal: 'Goal', obj: 'Ball', duration: 2 },
    },
    tools: structuredClone(BASIC_TOOLS), toolNames: ['obj1', 'obj2', 'obj3'],
    sucText: 'Get the red ball into the green goal',
  };
}

/** The level file's text as the shipped files write it (Python's json.dumps: ", " and ": "). */
export function serialize(v) {
  if (v === null || v === undefined) return 'null';
  if (typeof v === 'number') return Number.isFinite(v) ? JSON.stringify(v) : 'null';
  if (typeof v === 'string' || typeof v === 'boolean') return JSON.stringify(v);
  if (Array.isArray(v)) return `[${v.map(serialize).join(', ')}]`;
  return `{${Object.entries(v).filter(([, x]) => x !== undefined).map(([k, x]) => `${JSON.stringify(k)}: ${serialize(x)}`).join(', ')}}`;
}

// ----- small helpers --------------------------------------------------------------------

const isObj = (v) => v !== null && typeof v === 'object' && !Array.isArray(v);
const entries = (v) => (isObj(v) ? Object.entries(v) : []);
const num = (v, d = 0) => {
  const x = typeof v === 'string' ? Number(v.trim()) : v;
  return typeof x === 'number' && Number.isFinite(x) ? x : d;
};
const isPt = (p) => Array.isArray(p) && p.length === 2 && typeof p[0] === 'number' && typeof p[1] === 'number';
const ptsOk = (a) => Array.isArray(a) && a.length > 0 && a.every(isPt);
const round = (x, d = 2) => {
  const k = 10 ** d;
  const r = Math.round(x * k) / k;
  return Object.is(r, -0) ? 0 : r;
};
const el = (tag, props = {}, ...kids) => {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(props)) {
    if (k === 'class') e.className = v;
    else if (k === 'dataset') Object.assign(e.dataset, v);
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null && v !== false) e.setAttribute(k, v === true ? '' : v);
  }
  for (const kid of kids.flat()) if (kid != null) e.append(kid);
  return e;
};

/** Puts `key` into `o` (returns the object to store: a new one when the key is new, so that
 * it lands where the shipped files put it). */
function withKey(o, key, value) {
  if (key in o) {
    o[key] = value;
    return o;
  }
  const rank = (k) => { const i = KEY_ORDER.indexOf(k); return i < 0 ? KEY_ORDER.length : i; };
  const out = {};
  let placed = false;
  for (const [k, v] of Object.entries(o)) {
    if (!placed && rank(k) > rank(key) && rank(k) < KEY_ORDER.length) {
      out[key] = value;
      placed = true;
    }
    out[k] = v;
  }
  if (!placed) out[key] = value;
  return out;
}

/** The point lists of an object or block (what a move, scale or rotation changes). */
function pointLists(o) {
  switch (o?.type) {
    case 'Compound': return Array.isArray(o.polys) ? o.polys.filter(ptsOk) : [];
    case 'Container': return ptsOk(o.points) ? [o.points] : [];
    case 'Ball': return isPt(o.position) ? [[o.position]] : [];
    default: return ptsOk(o?.vertices) ? [o.vertices] : [];
  }
}

function bbox(o) {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  const r = o?.type === 'Ball' ? Math.max(0, num(o.radius)) : 0;
  for (const l of pointLists(o)) for (const [x, y] of l) {
    x0 = Math.min(x0, x - r); y0 = Math.min(y0, y - r); x1 = Math.max(x1, x + r); y1 = Math.max(y1, y + r);
  }
  if (!Number.isFinite(x0)) return null;
  return { x0, y0, x1, y1, cx: (x0 + x1) / 2, cy: (y0 + y1) / 2, w: x1 - x0, h: y1 - y0 };
}

/** Applies `f` to every point of `o`, reading them from `from` (a copy taken at drag start). */
function mapPoints(o, from, f, digits = 2) {
  const m = (p) => { const q = f(p); return [round(q[0], digits), round(q[1], digits)]; };
  switch (o.type) {
    case 'Compound': o.polys = from.polys.map((p) => (ptsOk(p) ? p.map(m) : p)); break;
    case 'Container': if (ptsOk(from.points)) o.points = from.points.map(m); break;
    case 'Ball': if (isPt(from.position)) o.position = m(from.position); break;
    default: if (ptsOk(from.vertices)) o.vertices = from.vertices.map(m);
  }
}

function pointInPoly(x, y, pts) {
  let inside = false;
  for (let i = 0, j = pts.length - 1; i < pts.length; j = i++) {
    const [xi, yi] = pts[i], [xj, yj] = pts[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) inside = !inside;
  }
  return inside;
}

function distToSegment(x, y, [ax, ay], [bx, by]) {
  const dx = bx - ax, dy = by - ay;
  const t = dx || dy ? Math.max(0, Math.min(1, ((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy))) : 0;
  return Math.hypot(x - ax - t * dx, y - ay - t * dy);
}

/** The container's wall quads, as geom::container_walls builds them (for drawing only; the
 * parser checks the real ones). */
export function containerWalls(points, width) {
  const r = width / 2, n = points.length;
  const angle = ([x, y]) => Math.atan2(y, x);
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1]];
  const cap = (p, dir) => {
    const a = angle(dir);
    if (a <= -Math.PI / 4 && a >= (-3 * Math.PI) / 4) return [[p[0] - r, p[1]], [p[0] + r, p[1]]];
    if (a >= Math.PI / 4 && a <= (3 * Math.PI) / 4) return [[p[0] + r, p[1]], [p[0] - r, p[1]]];
    if (a >= -Math.PI / 4 && a <= Math.PI / 4) return [[p[0], p[1] - r], [p[0], p[1] + r]];
    return [[p[0], p[1] + r], [p[0], p[1] - r]];
  };
  const twoPi = 2 * Math.PI;
  let [prev1, prev2] = cap(points[0], sub(points[1], points[0]));
  const out = [];
  for (let i = 1; i < n - 1; i++) {
    const pi = points[i];
    const angm = angle(sub(points[i - 1], pi)), angp = angle(sub(points[i + 1], pi));
    const angi = (angm - angp) % twoPi;
    let angn = (angp + angi / 2) % twoPi;
    if (angn < 0) angn += twoPi;
    const xd = Math.cos(angn) >= 0 ? r : -r, yd = Math.sin(angn) >= 0 ? r : -r;
    let n3 = [pi[0] + xd, pi[1] + yd], n4 = [pi[0] - xd, pi[1] - yd];
    const a = sub(n3, prev2), b = sub(n4, prev2);
    if (a[0] * b[1] - a[1] * b[0] > 0) [n3, n4] = [n4, n3];
    out.push([prev1, prev2, n3, n4]);
    prev1 = n4;
    prev2 = n3;
  }
  const last = points[n - 1];
  const [a, b] = cap(last, sub(points[n - 2], last));
  out.push([prev1, prev2, a, b]);
  return out;
}

/** The scene description render.js draws (the layout of scene.rs' SceneDesc), built from
 * the file itself so that an invalid file is drawn too; objects that cannot be drawn are
 * left out. */
export function sceneOf(doc) {
  const w = isObj(doc?.world) ? doc.world : {};
  const dims = isPt(w.dims) && w.dims[0] > 0 && w.dims[1] > 0 ? w.dims : [600, 600];
  const d = isObj(w.defaults) ? w.defaults : {};
  const objects = [];
  for (const [name, o] of entries(w.objects)) {
    if (!isObj(o)) continue;
    const dynamic = o.type !== 'Goal' && num(o.density ?? d.density, 1) !== 0;
    const def = dynamic ? 'blue' : (typeof d.color === 'string' ? d.color : 'black');
    const fill = typeof o.color === 'string' ? o.color : null;
    const desc = { name, kind: String(o.type ?? '').toLowerCase(), color: fill ?? def, region_color: null, dynamic,
      body: null, target: false, pose: [0, 0, 0], shapes: [], region: null };
    try {
      if (o.type === 'Ball') {
        if (!isPt(o.position) || !(num(o.radius) > 0)) continue;
        desc.shapes = [{ type: 'circle', center: o.position, radius: num(o.radius) }];
      } else if (o.type === 'Poly') {
        if (!ptsOk(o.vertices) || o.vertices.length < 3) continue;
        desc.shapes = [{ type: 'polygon', points: o.vertices }];
      } else if (o.type === 'Compound') {
        desc.shapes = pointLists(o).filter((p) => p.length >= 3).map((p) => ({ type: 'polygon', points: p }));
      } else if (o.type === 'Goal') {
        if (!ptsOk(o.vertices) || o.vertices.length < 3) continue;
        desc.color = null;
        desc.region = o.vertices;
        desc.region_color = fill;
      } else if (o.type === 'Container') {
        if (!ptsOk(o.points) || o.points.length < 3 || !(num(o.width) > 0)) continue;
        desc.shapes = containerWalls(o.points, num(o.width)).map((p) => ({ type: 'polygon', points: p }));
        desc.color = (typeof o.outerColor === 'string' ? o.outerColor : null) ?? fill ?? def;
        desc.region = o.points;
        desc.region_color = typeof o.innerColor === 'string' ? o.innerColor : null;
      } else continue;
    } catch {
      continue;
    }
    objects.push(desc);
  }
  const blocks = entries(w.blocks).filter(([, b]) => isObj(b) && ptsOk(b.vertices) && b.vertices.length >= 3)
    .map(([name, b]) => ({ name, color: typeof b.color === 'string' ? b.color : 'grey', points: b.vertices }));
  return { id: '', width: dims[0], height: dims[1], background: typeof d.bk_color === 'string' ? d.bk_color : 'white',
    objects, blocks, tools: [], bodies: 0 };
}

/** Where a parser location points: `{kind: object|block|tool|gcond|level, name, field}`. */
export function locate(doc, location) {
  const w = isObj(doc?.world) ? doc.world : {};
  const longest = (prefix, names) => {
    let best = null;
    for (const n of names) {
      const p = prefix + n;
      if ((location === p || location.startsWith(`${p}.`) || location.startsWith(`${p}[`)) && (!best || n.length > best.length)) best = n;
    }
    return best;
  };
  const field = (prefix, name) => location.slice(prefix.length + name.length).replace(/^\./, '');
  let n = longest('world.objects.', Object.keys(isObj(w.objects) ? w.objects : {}));
  if (n != null) return { kind: 'object', name: n, field: field('world.objects.', n) };
  n = longest('world.blocks.', Object.keys(isObj(w.blocks) ? w.blocks : {}));
  if (n != null) return { kind: 'block', name: n, field: field('world.blocks.', n) };
  n = longest('tools.', Object.keys(isObj(doc?.tools) ? doc.tools : {}));
  if (n != null) return { kind: 'tool', name: n, field: field('tools.', n) };
  const m = /^toolNames\[(\d+)\]/.exec(location);
  if (m && Array.isArray(doc?.toolNames)) return { kind: 'tool', name: String(doc.toolNames[Number(m[1])]), field: '' };
  if (location.startsWith('world.gcond')) return { kind: 'gcond', name: '', field: location.slice('world.gcond'.length).replace(/^\./, '') };
  return { kind: 'level', name: '', field: location };
}

function uniqueName(taken, base) {
  const stem = base.replace(/_?\d+$/, '') || 'Object';
  if (!taken.has(base)) return base;
  for (let i = 2; ; i++) if (!taken.has(`${stem}${i}`)) return `${stem}${i}`;
}

const rect = (cx, cy, w, h) => [[cx - w / 2, cy - h / 2], [cx - w / 2, cy + h / 2], [cx + w / 2, cy + h / 2], [cx + w / 2, cy - h / 2]];

/** A new object of each kind, with defaults, centred at (cx, cy). */
function newObject(kind, cx, cy) {
  switch (kind) {
    case 'Ball': return { type: 'Ball', color: 'blue', density: 1, position: [cx, cy], radius: 15 };
    case 'Poly': return { type: 'Poly', color: 'black', density: 0, vertices: rect(cx, cy, 100, 20) };
    case 'Compound': return { type: 'Compound', color: 'blue', density: 1, polys: [rect(cx - 20, cy, 10, 60), rect(cx + 5, cy - 25, 40, 10)] };
    case 'Container': return { type: 'Container', color: 'black', density: 0,
      points: [[cx - 30, cy + 40], [cx - 30, cy - 40], [cx + 30, cy - 40], [cx + 30, cy + 40]], width: 10, innerColor: 'green', outerColor: 'black' };
    case 'Goal': return { type: 'Goal', color: 'green', density: 0, vertices: rect(cx, cy, 80, 40) };
    case 'Block': return { color: 'grey', vertices: rect(cx, cy, 100, 60) };
    default: throw new Error(`unknown kind ${kind}`);
  }
}

// ----- the studio -------------------------------------------------------------------------

export class Studio {
  constructor({ wasm, params, onFatal }) {
    this.wasm = wasm;
    this.params = params;
    this.onFatal = onFatal ?? ((e) => { throw e; });
    this.doc = null;
    this.file = 'MyLevel.json';
    this.sel = null; // {kind: 'object'|'block', name}
    this.undoStack = [];
    this.redoStack = [];
    this.op = null; // the drag in progress
    this.hoverName = null;
    this.snap = true;
    this.snapStep = 10;
    this.validation = { ok: false };
    this.warnings = [];
    this.map = null; // the solution map: {step, points, tools: {name: Uint8Array}, done, ...}
    this.mapLayer = 'all';
    this.stats = { work: [], intervals: [] };
    this.dirty = true;
    this.docChanged = true;
    this.savedDensity = new Map();
    this.build();
    this.view = new SceneView(this.canvas);
    this.frameFn = (t) => this.frame(t);
    this.raf = requestAnimationFrame(this.frameFn);
  }

  // ----- DOM --------------------------------------------------------------------------

  build() {
    document.body.classList.add('studio-mode');
    document.getElementById('game').hidden = true;
    document.getElementById('title').textContent = 'Virtual Tools · Level studio';
    const B = (id, label, title, onclick, cls = 'secondary') => el('button', { id, type: 'button', class: cls, title, onclick }, label);
    this.levelSelect = el('select', { id: 'studio-open', 'aria-label': 'Open a shipped level', onchange: () => {
      const id = this.levelSelect.value;
      this.levelSelect.value = '';
      if (id) this.guard(() => this.openShipped(id));
    } }, el('option', { value: '' }, 'Open level…'));
    for (const l of this.wasm.levels()) this.levelSelect.append(el('option', { value: l.id }, l.id.replace(/_/g, ' ')));
    this.fileInput = el('input', { type: 'file', accept: '.json,application/json', hidden: true, onchange: async () => {
      const f = this.fileInput.files[0];
      this.fileInput.value = '';
      if (f) this.importText(await f.text(), f.name);
    } });
    const add = (kind, label) => B(`studio-add-${kind.toLowerCase()}`, label, `Add a ${label.toLowerCase()}`, () => this.add(kind));
    this.snapBox = el('input', { id: 'studio-snap', type: 'checkbox', checked: true, onchange: () => { this.snap = this.snapBox.checked; this.dirty = true; } });
    this.snapStepInput = el('input', { id: 'studio-snap-step', type: 'number', min: '1', step: '1', value: '10', 'aria-label': 'Grid step (px)',
      onchange: () => { this.snapStep = Math.max(1, num(Number(this.snapStepInput.value), 10)); this.dirty = true; } });
    this.exportBtn = B('studio-export', 'Export', 'Download the level file (JSON)', () => this.exportFile(), 'primary');
    this.playBtn = B('studio-play', 'Play', 'Play the edited level in free play (new tab)', () => this.tryIt(false));
    this.watchBtn = B('studio-watch', 'Watch the model', 'The model plays the edited level (new tab)', () => this.tryIt(true));
    this.undoBtn = B('studio-undo', 'Undo', 'Undo (Ctrl+Z)', () => this.undo());
    this.redoBtn = B('studio-redo', 'Redo', 'Redo (Ctrl+Shift+Z)', () => this.redo());
    const toolbar = el('div', { class: 'studio-toolbar', role: 'toolbar' },
      el('span', { class: 'group' }, B('studio-new', 'New', 'A new level (walls, a ball, a goal)', () => this.newLevel()), this.levelSelect,
        B('studio-import', 'Import…', 'Open a level file', () => this.fileInput.click()),
        B('studio-paste', 'Paste…', 'Paste a level file\'s text', () => this.pasteDialog()), this.exportBtn, this.fileInput),
      el('span', { class: 'group' }, el('span', { class: 'label' }, 'Add'), add('Ball', 'Ball'), add('Poly', 'Polygon'),
        add('Compound', 'Compound'), add('Container', 'Container'), add('Goal', 'Goal'), add('Block', 'Blocker')),
      el('span', { class: 'group' }, this.undoBtn, this.redoBtn,
        B('studio-dup', 'Duplicate', 'Duplicate (Ctrl+D)', () => this.duplicate()),
        B('studio-delete', 'Delete', 'Delete (Del)', () => this.remove())),
      el('label', { class: 'group check' }, this.snapBox, 'Snap', this.snapStepInput, 'px'),
      el('span', { class: 'group' }, this.playBtn, this.watchBtn));
    this.canvas = el('canvas', { id: 'studio-canvas', 'aria-label': 'Level editor', tabindex: '0' });
    this.stage = el('div', { id: 'studio-stage', class: 'studio-stage' }, this.canvas);
    this.validEl = el('div', { id: 'studio-validation', class: 'studio-validation', role: 'status', 'data-state': 'pending' });
    this.flashEl = el('div', { id: 'studio-flash', class: 'studio-flash', role: 'alert', hidden: true });
    this.warnEl = el('ul', { id: 'studio-warnings', class: 'studio-warnings' });
    this.listEl = el('ul', { id: 'studio-list', class: 'studio-list' });
    this.propsEl = el('section', { id: 'studio-props', class: 'studio-props' });
    this.levelEl = el('section', { id: 'studio-level', class: 'studio-level' });
    this.mapEl = el('section', { id: 'studio-map', class: 'studio-map' });
    const side = el('aside', { class: 'studio-side' }, this.validEl, this.flashEl, this.warnEl,
      el('details', { open: true, class: 'studio-box' }, el('summary', {}, 'Objects'), this.listEl),
      el('div', { class: 'studio-box' }, this.propsEl),
      el('details', { open: true, class: 'studio-box' }, el('summary', {}, 'Solution map'), this.mapEl),
      el('details', { open: true, class: 'studio-box' }, el('summary', {}, 'Level, goal and tools'), this.levelEl));
    this.root = el('section', { id: 'studio', class: 'studio' }, toolbar, el('div', { class: 'studio-main' }, this.stage, side));
    document.getElementById('app').append(this.root);
    this.buildMapPanel();

    const input = (e) => {
      const { width, height } = this.sceneSize();
      return clientToWorld(this.canvas, width, height, e.clientX, e.clientY);
    };
    this.canvas.addEventListener('pointerdown', (e) => {
      if (!e.isPrimary || (e.pointerType === 'mouse' && e.button !== 0)) return;
      this.canvas.focus({ preventScroll: true });
      this.canvas.setPointerCapture?.(e.pointerId);
      this.guard(() => this.pointerDown(input(e), e));
      e.preventDefault();
    });
    this.canvas.addEventListener('pointermove', (e) => { if (e.isPrimary) this.guard(() => this.pointerMove(input(e), e)); });
    const up = (e) => { if (e.isPrimary) this.guard(() => this.pointerUp(input(e))); };
    this.canvas.addEventListener('pointerup', up);
    this.canvas.addEventListener('pointercancel', up);
    window.addEventListener('keydown', (e) => this.guard(() => this.key(e)));
    window.addEventListener('resize', () => this.layout());
    window.addEventListener('paste', (e) => {
      if (this.isTyping(e.target)) return;
      const t = e.clipboardData?.getData('text') ?? '';
      if (t.trim().startsWith('{')) {
        e.preventDefault();
        this.importText(t, 'pasted.json');
      }
    });
    this.root.addEventListener('dragover', (e) => { e.preventDefault(); this.root.classList.add('drop'); });
    this.root.addEventListener('dragleave', () => this.root.classList.remove('drop'));
    this.root.addEventListener('drop', async (e) => {
      e.preventDefault();
      this.root.classList.remove('drop');
      const f = e.dataTransfer?.files?.[0];
      if (f) this.importText(await f.text(), f.name);
      else {
        const t = e.dataTransfer?.getData('text') ?? '';
        if (t) this.importText(t, 'dropped.json');
      }
    });
  }

  guard(fn) {
    try {
      return fn();
    } catch (e) {
      this.onFatal(e);
      return undefined;
    }
  }

  isTyping(t) {
    return t instanceof HTMLInputElement || t instanceof HTMLTextAreaElement || t instanceof HTMLSelectElement || t?.isContentEditable;
  }

  layout() {
    const header = Math.ceil(document.getElementById('topbar').getBoundingClientRect().bottom);
    const footer = Math.ceil(document.getElementById('footer').getBoundingClientRect().height);
    const bar = Math.ceil(this.root.querySelector('.studio-toolbar').getBoundingClientRect().height);
    const side = window.innerWidth >= 900 ? 400 : 0;
    const { width, height } = this.sceneSize();
    const availW = window.innerWidth - side - 48;
    const availH = window.innerHeight - header - footer - bar - 48;
    let size = Math.floor(Math.min(availW, (availH * width) / height));
    size = Math.max(240, size);
    this.view.setScene(this.scene ?? sceneOf(this.doc));
    this.view.resize(size);
    this.dirty = true;
  }

  sceneSize() {
    const s = this.scene ?? { width: 600, height: 600 };
    return { width: s.width, height: s.height };
  }

  // ----- the document -----------------------------------------------------------------

  async start() {
    const p = this.params;
    if (p.get('levelUrl')) {
      const url = p.get('levelUrl');
      const got = await fetchLevelFile(url);
      const { text } = got;
      const name = got.file || 'level.json';
      let doc;
      try {
        doc = JSON.parse(text);
      } catch (e) {
        throw new Error(`the level file ${url} is not JSON: ${e.message}`);
      }
      this.load(doc, /\.json$/i.test(name) ? name : `${name}.json`);
    } else if (p.get('level')) {
      this.openShipped(p.get('level'), false);
    } else {
      let saved = null;
      try {
        saved = JSON.parse(localStorage.getItem(STORE_KEY) ?? 'null');
      } catch { /* a broken autosave starts afresh */ }
      if (saved && typeof saved.json === 'string') {
        try {
          this.load(JSON.parse(saved.json), saved.file || 'MyLevel.json');
          this.restored = true;
        } catch { saved = null; }
      }
      if (!saved) this.load(blankLevel(), 'MyLevel.json');
    }
    this.layout();
  }

  openShipped(id, undoable = true) {
    const text = this.wasm.levelJson(id);
    if (undoable) this.checkpoint();
    this.load(JSON.parse(text), `${id}.json`);
  }

  newLevel() {
    this.checkpoint();
    this.load(blankLevel(), 'MyLevel.json');
  }

  /** A file's text from import, paste or drop: refused (with the reason) when it is not JSON. */
  importText(text, name) {
    let doc;
    try {
      doc = JSON.parse(text);
    } catch (e) {
      this.flash(`${name} is not a JSON file: ${e.message}`);
      return false;
    }
    if (!isObj(doc)) {
      this.flash(`${name} is not a level file (expected a JSON object)`);
      return false;
    }
    this.checkpoint();
    this.load(doc, /\.json$/i.test(name) ? name : `${name}.json`);
    return true;
  }

  load(doc, file) {
    this.doc = doc;
    this.file = file;
    this.sel = null;
    this.map = null;
    this.changed({ rebuild: true });
    this.layout();
  }

  /** The state before an edit, for undo. */
  checkpoint() {
    this.undoStack.push({ json: JSON.stringify(this.doc), file: this.file, sel: this.sel });
    if (this.undoStack.length > UNDO_LIMIT) this.undoStack.shift();
    this.redoStack = [];
  }

  undo() {
    const s = this.undoStack.pop();
    if (!s) return;
    this.redoStack.push({ json: JSON.stringify(this.doc), file: this.file, sel: this.sel });
    this.restore(s);
  }

  redo() {
    const s = this.redoStack.pop();
    if (!s) return;
    this.undoStack.push({ json: JSON.stringify(this.doc), file: this.file, sel: this.sel });
    this.restore(s);
  }

  restore(s) {
    this.doc = JSON.parse(s.json);
    this.file = s.file;
    this.sel = s.sel && this.item(s.sel) ? s.sel : null;
    this.changed({ rebuild: true });
    this.layout();
  }

  /** One edit: `fn` changes the document; undoable, re-validated, autosaved. */
  edit(fn, { rebuild = true } = {}) {
    const before = { json: JSON.stringify(this.doc), file: this.file, sel: this.sel };
    fn();
    this.writeTool();
    if (JSON.stringify(this.doc) === before.json && this.file === before.file) return;
    this.undoStack.push(before);
    if (this.undoStack.length > UNDO_LIMIT) this.undoStack.shift();
    this.redoStack = [];
    this.changed({ rebuild });
  }

  changed({ rebuild = false } = {}) {
    this.docChanged = true;
    this.dirty = true;
    if (this.map && !this.map.stale) {
      this.map.stale = true;
      this.renderMap();
    }
    if (rebuild) this.rebuildPanels();
    clearTimeout(this.saveTimer);
    this.saveTimer = setTimeout(() => this.autosave(), 250);
  }

  autosave() {
    try {
      localStorage.setItem(STORE_KEY, JSON.stringify({ file: this.file, json: this.text(), savedAt: new Date().toISOString() }));
    } catch { /* full or disabled storage: the work stays in the page */ }
  }

  world() {
    if (!isObj(this.doc.world)) this.doc.world = {};
    return this.doc.world;
  }

  /** The objects (or blocks) map, created if absent. */
  bag(kind) {
    const w = this.world();
    const k = kind === 'block' ? 'blocks' : 'objects';
    if (!isObj(w[k])) w[k] = {};
    return w[k];
  }

  item(sel = this.sel) {
    if (!sel) return null;
    if (sel.kind === 'tool') return this.toolItem(sel.name);
    const w = isObj(this.doc?.world) ? this.doc.world : {};
    const bag = sel.kind === 'block' ? w.blocks : w.objects;
    return isObj(bag) && isObj(bag[sel.name]) ? bag[sel.name] : null;
  }

  setItem(sel, o) {
    if (sel.kind === 'tool') {
      if (this.toolObj && ptsOk(o?.polys?.[0])) this.toolObj.obj = o;
      this.writeTool();
      return;
    }
    this.bag(sel.kind)[sel.name] = o;
  }

  /** A tool being edited on the scene: its polygons as a Compound with the placement point at
   * the scene's centre (edited like an object, written back relative to that point). */
  toolItem(name) {
    const polys = isObj(this.doc?.tools) ? this.doc.tools[name] : null;
    if (!Array.isArray(polys)) return null;
    const src = JSON.stringify(polys);
    if (!this.toolObj || this.toolObj.name !== name || this.toolObj.src !== src) {
      const { width, height } = this.sceneSize();
      const cx = Math.round(width / 2), cy = Math.round(height / 2);
      const obj = { type: 'Compound', polys: polys.map((p) => (ptsOk(p) ? p.map(([x, y]) => [x + cx, y + cy]) : p)) };
      this.toolObj = { name, src, obj, cx, cy };
    }
    return this.toolObj.obj;
  }

  writeTool() {
    const t = this.toolObj;
    if (this.sel?.kind !== 'tool' || !t || t.name !== this.sel.name || !isObj(this.doc.tools)) return;
    this.doc.tools[t.name] = t.obj.polys.map((p) => (ptsOk(p) ? p.map(([x, y]) => [round(x - t.cx), round(y - t.cy)]) : p));
    t.src = JSON.stringify(this.doc.tools[t.name]);
  }

  text() {
    return serialize(this.doc);
  }

  allNames() {
    const w = isObj(this.doc?.world) ? this.doc.world : {};
    return new Set([...Object.keys(isObj(w.objects) ? w.objects : {}), ...Object.keys(isObj(w.blocks) ? w.blocks : {})]);
  }

  // ----- validation ---------------------------------------------------------------------

  validate() {
    const json = this.text();
    let v;
    try {
      v = this.wasm.validateLevel(this.file, json);
    } catch (e) {
      v = { ok: false, location: '(file)', message: String(e.message ?? e), text: String(e.message ?? e) };
    }
    v.where = v.ok ? null : locate(this.doc, v.location);
    this.validation = v;
    this.json = json;
    this.warnings = v.ok ? this.lint() : [];
    this.showWarnings();
    if (v.ok) this.probeNoTool(json);
    // The DOM only when the verdict changes (a drag validates every frame).
    const shown = `${v.ok ? 'ok' : v.text}\n${this.file}\n${this.sel?.kind}:${this.sel?.name}`;
    if (shown === this.shownVerdict) return;
    this.shownVerdict = shown;
    const box = this.validEl;
    box.dataset.state = v.ok ? 'valid' : 'invalid';
    box.replaceChildren();
    if (v.ok) {
      box.append(el('b', {}, 'Valid'), ` · ${this.file} · the crate's parser accepts it`);
    } else {
      box.append(el('b', {}, 'Invalid: '), el('span', { id: 'studio-error' }, v.text));
      const w = v.where;
      if (w && (w.kind === 'object' || w.kind === 'block') && !(this.sel?.name === w.name && this.sel?.kind === w.kind)) {
        box.append(' ', el('button', { type: 'button', class: 'link', onclick: () => this.select({ kind: w.kind, name: w.name }) }, `Select ${w.name}`));
      }
    }
    for (const b of [this.exportBtn, this.playBtn, this.watchBtn, this.mapRun]) if (b) b.disabled = !v.ok || (b === this.mapRun && !!this.job);
    this.exportBtn.title = v.ok ? 'Download the level file (JSON)' : 'Fix the error first: an invalid level cannot be exported';
    this.markInvalid();
  }

  showWarnings() {
    const key = this.warnings.map((w) => `${w.kind}:${w.name}:${w.field}:${w.text}`).join('\n');
    if (key === this.shownWarnings) return;
    this.shownWarnings = key;
    this.warnEl.replaceChildren(...this.warnings.map((w) => el('li', { dataset: { kind: w.kind, name: w.name, field: w.field } }, w.text, ' ',
      el('button', { type: 'button', class: 'link', onclick: () => this.select({ kind: w.kind, name: w.name }) }, `Select ${w.name}`))));
    this.markInvalid();
  }

  /** Warnings the parser does not give: things that are allowed but probably not meant. Each
   * names its object (`kind`, `name`) and, where one is to blame, the field (`field`). */
  lint() {
    const out = [];
    const { width, height } = sceneOf(this.doc);
    const geomKey = (o) => ({ Ball: 'position', Compound: 'polys', Container: 'points' })[o.type] ?? 'vertices';
    for (const [kind, bag] of [['object', this.doc.world.objects], ['block', this.doc.world.blocks]]) {
      for (const [name, o] of entries(bag)) {
        const b = bbox(o);
        if (!b || name.startsWith('_')) continue;
        const field = kind === 'block' ? 'vertices' : geomKey(o);
        if (b.x1 < 0 || b.y1 < 0 || b.x0 > width || b.y0 > height) out.push({ kind, name, field, text: `${name} is outside the scene.` });
        else if (b.x0 < -1 || b.y0 < -1 || b.x1 > width + 1 || b.y1 > height + 1) out.push({ kind, name, field, text: `${name} is partly outside the scene.` });
        if (kind === 'object' && o.type === 'Goal' && num(o.density) !== 0 && o.density !== undefined) {
          out.push({ kind, name, field: 'density', text: `${name}: a Goal is always static (its density is ignored).` });
        }
      }
    }
    if (this.noTool && this.noTool.json === this.json && this.noTool.solved) {
      // The object the goal condition is about (the region itself for ManyInGoal and AnyInGoal).
      const g = this.doc.world.gcond;
      const name = typeof g?.obj === 'string' ? g.obj : String(g?.goal ?? '');
      const how = typeof g?.obj === 'string' ? `${g.obj} ${g.type === 'SpecificTouch' ? 'touches' : 'reaches'} ${g.goal} by itself` : `${g?.goal} is satisfied by itself`;
      out.push({ kind: 'object', name, field: '', text: `The level is solved without placing any tool (${how}).` });
    }
    return out;
  }

  /** Runs the level with no tool in a worker; a level that solves itself gets a warning. */
  probeNoTool(json) {
    clearTimeout(this.probeTimer);
    if (this.noTool?.json === json) return;
    this.probeTimer = setTimeout(() => {
      if (!this.probe) {
        this.probe = new Worker(new URL('./studio-worker.js', import.meta.url), { type: 'module' });
        this.probe.onmessage = (e) => {
          const m = e.data;
          if (m.type !== 'notool') return;
          this.noTool = { json: m.json, solved: m.outcome?.status === 'solved' };
          if (m.json === this.json && this.validation.ok) {
            this.warnings = this.lint();
            this.showWarnings();
          }
        };
      }
      this.probe.postMessage({ type: 'notool', file: this.file, json });
    }, 400);
  }

  markInvalid() {
    const w = this.validation.where;
    const warned = (kind, name) => this.warnings.some((x) => x.kind === kind && x.name === name);
    for (const li of this.listEl.children) {
      li.classList.toggle('invalid', !!w && li.dataset.kind === w.kind && li.dataset.name === w.name);
      li.classList.toggle('warning', warned(li.dataset.kind, li.dataset.name));
    }
    // The selection's fields a warning blames (amber), beside the error's field (red).
    const blamed = this.sel ? this.warnings.filter((x) => x.field && x.kind === this.sel.kind && x.name === this.sel.name).map((x) => x.field) : [];
    for (const f of this.root.querySelectorAll('[data-scope="item"] [data-field]')) {
      f.classList.toggle('warning', f.dataset.field.split(' ').some((k) => blamed.includes(k)));
    }
    for (const f of this.root.querySelectorAll('[data-field]')) {
      const scope = f.closest('[data-scope]')?.dataset.scope ?? '';
      let bad = false;
      if (w) {
        const key = w.field.split(/[.[]/)[0];
        if (scope === 'item' && this.sel && w.kind === this.sel.kind && w.name === this.sel.name) bad = f.dataset.field.split(' ').includes(key);
        else if (scope === 'gcond' && w.kind === 'gcond') bad = f.dataset.field.split(' ').includes(key);
        else if (scope === `tool:${w.name}` && w.kind === 'tool') bad = true;
        else if (scope === 'level' && w.kind === 'level') bad = f.dataset.field.split(' ').some((k) => w.field.startsWith(k));
      }
      f.classList.toggle('invalid', bad);
    }
    this.dirty = true;
  }

  flash(text) {
    this.flashEl.textContent = text;
    this.flashEl.hidden = false;
    clearTimeout(this.flashTimer);
    this.flashTimer = setTimeout(() => { this.flashEl.hidden = true; }, 8000);
  }

  // ----- editing operations -------------------------------------------------------------

  /** `reveal: false` leaves the scroll position alone (a drag that selects reveals the panel
   * when it ends: scrolling at its start moved the canvas under the pointer). */
  select(sel, { reveal = true } = {}) {
    this.sel = sel && this.item(sel) ? sel : null;
    this.rebuildPanels();
    if (this.sel && reveal) this.revealPanel();
    this.dirty = true;
  }

  revealPanel() {
    this.propsEl.parentElement.scrollIntoView?.({ block: 'nearest' });
  }

  /** A new object at the centre of the scene (snapped). */
  add(kind) {
    const { width, height } = this.sceneSize();
    const s = this.snap ? this.snapStep : 1;
    const cx = Math.round(width / 2 / s) * s, cy = Math.round(height / 2 / s) * s;
    const o = newObject(kind, cx, cy);
    const name = uniqueName(this.allNames(), kind === 'Block' ? 'Blocker' : kind);
    const sel = { kind: kind === 'Block' ? 'block' : 'object', name };
    this.edit(() => {
      this.bag(sel.kind)[name] = o;
      this.sel = sel;
    });
  }

  duplicate() {
    const o = this.item();
    if (!o || this.sel.kind === 'tool') return;
    const sel = this.sel;
    const name = uniqueName(this.allNames(), `${sel.name}2`);
    const copy = structuredClone(o);
    const d = this.snap ? Math.max(this.snapStep, 10) : 10;
    mapPoints(copy, o, ([x, y]) => [x + d, y - d]);
    if ('name' in copy) copy.name = name;
    this.edit(() => {
      // Right after the original, so drawing (and body) order keeps related objects together.
      const bag = this.bag(sel.kind);
      const out = {};
      for (const [k, v] of Object.entries(bag)) {
        out[k] = v;
        if (k === sel.name) out[name] = copy;
      }
      this.world()[sel.kind === 'block' ? 'blocks' : 'objects'] = out;
      this.sel = { kind: sel.kind, name };
    });
  }

  remove() {
    if (!this.item() || this.sel.kind === 'tool') return;
    const sel = this.sel;
    this.edit(() => {
      delete this.bag(sel.kind)[sel.name];
      this.sel = null;
    });
  }

  rename(sel, to) {
    to = to.trim();
    if (!to || to === sel.name) return;
    if (this.allNames().has(to)) {
      this.flash(`There is already an object named ${to}.`);
      this.rebuildPanels();
      return;
    }
    this.edit(() => {
      const bag = this.bag(sel.kind);
      const out = {};
      for (const [k, v] of Object.entries(bag)) out[k === sel.name ? to : k] = v;
      this.world()[sel.kind === 'block' ? 'blocks' : 'objects'] = out;
      if (isObj(out[to]) && 'name' in out[to]) out[to].name = to;
      // The goal condition follows the rename.
      const g = this.world().gcond;
      if (isObj(g) && sel.kind === 'object') {
        for (const k of ['goal', 'obj']) if (g[k] === sel.name) g[k] = to;
        for (const k of ['objlist', 'exclusions']) if (Array.isArray(g[k])) g[k] = g[k].map((n) => (n === sel.name ? to : n));
      }
      this.sel = { kind: sel.kind, name: to };
    });
  }

  nudge(dx, dy) {
    const o = this.item();
    if (!o) return;
    const from = structuredClone(o);
    this.edit(() => mapPoints(o, from, ([x, y]) => [x + dx, y + dy]), { rebuild: false });
    this.syncPanel();
  }

  key(e) {
    if (this.isTyping(e.target)) return;
    if (document.querySelector('dialog[open]')) return;
    const mod = e.ctrlKey || e.metaKey;
    const k = e.key;
    if (mod && (k === 'z' || k === 'Z')) {
      e.preventDefault();
      if (e.shiftKey) this.redo(); else this.undo();
    } else if (mod && (k === 'y' || k === 'Y')) {
      e.preventDefault();
      this.redo();
    } else if (mod && (k === 'd' || k === 'D')) {
      e.preventDefault();
      this.duplicate();
    } else if (!mod && (k === 'Delete' || k === 'Backspace')) {
      if (this.sel) { e.preventDefault(); this.remove(); }
    } else if (!mod && k.startsWith('Arrow')) {
      if (!this.sel) return;
      e.preventDefault();
      const d = e.shiftKey ? 10 : 1;
      const [dx, dy] = { ArrowLeft: [-d, 0], ArrowRight: [d, 0], ArrowUp: [0, d], ArrowDown: [0, -d] }[k];
      this.nudge(dx, dy);
    } else if (k === 'Escape') {
      this.select(null);
    } else if (!mod && (k === 'g' || k === 'G')) {
      this.snap = !this.snap;
      this.snapBox.checked = this.snap;
      this.dirty = true;
    }
  }

  // ----- pointer ------------------------------------------------------------------------

  /** World units per CSS px of the canvas. */
  unitsPerCss() {
    const r = this.canvas.getBoundingClientRect();
    return r.width ? this.sceneSize().width / r.width : 1;
  }

  handles(o) {
    const b = bbox(o);
    if (!b) return [];
    const u = this.unitsPerCss();
    const out = [
      { kind: 'scale', x: b.x0, y: b.y0, ax: b.x1, ay: b.y1 }, { kind: 'scale', x: b.x1, y: b.y0, ax: b.x0, ay: b.y1 },
      { kind: 'scale', x: b.x0, y: b.y1, ax: b.x1, ay: b.y0 }, { kind: 'scale', x: b.x1, y: b.y1, ax: b.x0, ay: b.y0 },
    ];
    if (o.type !== 'Ball') out.push({ kind: 'rotate', x: b.cx, y: b.y1 + 22 * u });
    if (o.type !== 'Ball') {
      const lists = pointLists(o);
      lists.forEach((l, li) => l.forEach((p, pi) => out.push({ kind: 'vertex', x: p[0], y: p[1], li, pi })));
    }
    return out;
  }

  hit(p) {
    const sc = this.scene;
    if (!sc) return null;
    if (this.sel?.kind === 'tool') {
      const t = this.item();
      if (t && pointLists(t).some((q) => pointInPoly(p.x, p.y, q))) return { ...this.sel };
    }
    for (let i = sc.objects.length - 1; i >= 0; i--) {
      const o = sc.objects[i];
      const polys = o.shapes.filter((s) => s.type === 'polygon').map((s) => s.points);
      if (o.region) polys.push(o.region);
      if (polys.some((q) => pointInPoly(p.x, p.y, q))) return { kind: 'object', name: o.name };
      if (o.shapes.some((s) => s.type === 'circle' && Math.hypot(p.x - s.center[0], p.y - s.center[1]) <= s.radius)) return { kind: 'object', name: o.name };
      // Thin walls: within 3 CSS px of an edge.
      const tol = 3 * this.unitsPerCss();
      if (polys.some((q) => q.some((a, j) => distToSegment(p.x, p.y, a, q[(j + 1) % q.length]) <= tol))) return { kind: 'object', name: o.name };
    }
    for (let i = sc.blocks.length - 1; i >= 0; i--) {
      if (pointInPoly(p.x, p.y, sc.blocks[i].points)) return { kind: 'block', name: sc.blocks[i].name };
    }
    return null;
  }

  snapped(v) {
    return this.snap ? Math.round(v / this.snapStep) * this.snapStep : Math.round(v);
  }

  pointerDown(p, e) {
    const o = this.item();
    const tol = HANDLE_CSS * 0.75 * this.unitsPerCss();
    if (o) {
      // The box's handles first; with Alt, the vertices (which often sit on the box's corners).
      const first = e.altKey ? 'vertex' : 'box';
      const rank = (h) => ((h.kind === 'vertex') === (first === 'vertex') ? 0 : 1);
      const hs = this.handles(o).sort((a, b) => rank(a) - rank(b));
      const h = hs.find((q) => Math.abs(q.x - p.x) <= tol && Math.abs(q.y - p.y) <= tol);
      if (h) return this.beginOp(h.kind, p, { handle: h, shift: e.shiftKey });
    }
    const target = this.hit(p);
    if (!target) {
      this.select(null);
      return;
    }
    const fresh = !this.sel || this.sel.kind !== target.kind || this.sel.name !== target.name;
    if (fresh) this.select(target, { reveal: false });
    this.beginOp('move', p, { reveal: fresh });
  }

  beginOp(kind, p, extra) {
    const o = this.item();
    this.op = { kind, start: p, from: structuredClone(o), box: bbox(o), before: { json: JSON.stringify(this.doc), file: this.file, sel: this.sel },
      moved: false, ...extra };
    this.canvas.dataset.drag = kind;
  }

  pointerMove(p) {
    const op = this.op;
    if (!op) {
      const h = this.hit(p);
      const name = h ? `${h.kind}:${h.name}` : null;
      if (name !== this.hoverName) {
        this.hoverName = name;
        this.canvas.style.cursor = h ? 'move' : '';
        this.dirty = true;
      }
      return;
    }
    const o = this.item();
    if (!o) return;
    const { from, box } = op;
    if (op.kind === 'move') {
      // Moves go in whole grid steps (whole px without snapping), so an object keeps its
      // alignment (the shipped files' walls sit at 1 and 599).
      const dx = this.snapped(p.x - op.start.x), dy = this.snapped(p.y - op.start.y);
      mapPoints(o, from, ([x, y]) => [x + dx, y + dy]);
    } else if (op.kind === 'scale') {
      const h = op.handle;
      if (from.type === 'Ball') {
        const c = from.position;
        const r = Math.max(1, this.snap ? this.snapped(Math.max(Math.abs(p.x - c[0]), Math.abs(p.y - c[1]))) : round(Math.max(Math.abs(p.x - c[0]), Math.abs(p.y - c[1])), 1));
        o.radius = Math.max(1, r);
      } else {
        const nx = this.snapped(p.x), ny = this.snapped(p.y);
        let sx = box.w ? (nx - h.ax) / (h.x - h.ax) : 1, sy = box.h ? (ny - h.ay) / (h.y - h.ay) : 1;
        if (op.shift) sx = sy = Math.max(Math.abs(sx), Math.abs(sy)) * Math.sign(sx || 1);
        sx = Math.max(0.02, sx);
        sy = Math.max(0.02, sy);
        mapPoints(o, from, ([x, y]) => [h.ax + (x - h.ax) * sx, h.ay + (y - h.ay) * sy]);
        if (from.type === 'Container' && op.shift) o.width = round(num(from.width) * sx, 2);
      }
    } else if (op.kind === 'rotate') {
      let a = Math.atan2(p.y - box.cy, p.x - box.cx) - Math.atan2(op.start.y - box.cy, op.start.x - box.cx);
      if (this.snap) a = (Math.round((a * 180) / Math.PI / 15) * 15 * Math.PI) / 180;
      const c = Math.cos(a), s = Math.sin(a);
      mapPoints(o, from, ([x, y]) => [box.cx + (x - box.cx) * c - (y - box.cy) * s, box.cy + (x - box.cx) * s + (y - box.cy) * c]);
      op.angle = a;
    } else if (op.kind === 'vertex') {
      const { li, pi } = op.handle;
      const lists = pointLists(o);
      if (lists[li]?.[pi]) {
        const q = [this.snapped(p.x), this.snapped(p.y)];
        if (from.type === 'Compound') o.polys[li][pi] = q;
        else if (from.type === 'Container') o.points[pi] = q;
        else o.vertices[pi] = q;
      }
    }
    this.writeTool();
    op.moved = true;
    this.docChanged = true;
    this.dirty = true;
  }

  pointerUp() {
    const op = this.op;
    if (!op) return;
    this.op = null;
    delete this.canvas.dataset.drag;
    if (op.reveal && this.sel) this.revealPanel();
    if (!op.moved || JSON.stringify(this.doc) === op.before.json) return;
    this.undoStack.push(op.before);
    if (this.undoStack.length > UNDO_LIMIT) this.undoStack.shift();
    this.redoStack = [];
    this.changed({ rebuild: true });
  }

  // ----- drawing ------------------------------------------------------------------------

  frame(now) {
    this.raf = requestAnimationFrame(this.frameFn);
    if (this.lastNow != null && this.op) record(this.stats.intervals, now - this.lastNow);
    this.lastNow = now;
    if (!this.dirty && !this.docChanged) return;
    const t0 = performance.now();
    this.guard(() => {
      this.refresh();
      this.draw();
    });
    this.dirty = false;
    if (this.op) record(this.stats.work, performance.now() - t0);
  }

  /** Rebuilds the scene and validates the document if it changed since the last frame.
   * Export, Play, Watch and the map call it too: an edit committed by the click itself (a
   * field's change event fires on blur) must not go out on the previous frame's verdict. */
  refresh() {
    if (!this.docChanged) return;
    const prev = this.scene;
    this.scene = sceneOf(this.doc);
    if (prev && (prev.width !== this.scene.width || prev.height !== this.scene.height)) this.layout();
    this.view.setScene(this.scene);
    this.validate();
    if (this.op) this.syncPanel();
    this.docChanged = false;
    this.dirty = true;
  }

  draw() {
    const v = this.view;
    if (!v.scene) return;
    v.draw(null, null);
    const ctx = v.ctx, k = v.scale, H = this.scene.height, W = this.scene.width;
    const px = 1 / k; // one device px in world units
    const dpr = v.dpr;
    ctx.setTransform(k, 0, 0, -k, 0, H * k);
    // The grid.
    if (this.snap && this.snapStep * k >= 4) {
      ctx.beginPath();
      for (let x = this.snapStep; x < W; x += this.snapStep) { ctx.moveTo(x, 0); ctx.lineTo(x, H); }
      for (let y = this.snapStep; y < H; y += this.snapStep) { ctx.moveTo(0, y); ctx.lineTo(W, y); }
      ctx.strokeStyle = 'rgba(40, 60, 110, 0.08)';
      ctx.lineWidth = px;
      ctx.stroke();
    }
    this.drawMap(ctx);
    // Objects that draw nothing (no colour): a faint outline, so they can be found.
    ctx.setLineDash([4 * px * dpr, 3 * px * dpr]);
    for (const o of this.scene.objects) {
      if (o.color || o.region_color) continue;
      this.outline(ctx, o, 'rgba(0,0,0,0.35)', px * dpr);
    }
    ctx.setLineDash([]);
    const find = (kind, name) => (kind === 'block' ? this.scene.blocks.find((b) => b.name === name) : this.scene.objects.find((o) => o.name === name));
    if (this.hoverName && !this.op) {
      const [kind, ...rest] = this.hoverName.split(':');
      const o = find(kind, rest.join(':'));
      if (o) this.outline(ctx, o, 'rgba(240,168,28,0.7)', 1.5 * px * dpr);
    }
    // Warned objects: solid amber (the error's outline is dashed red, the selection's box
    // dashed orange); one wholly outside the scene gets a band on the nearest edge instead.
    for (const x of this.warnings) {
      const o = find(x.kind, x.name);
      const it = this.item({ kind: x.kind, name: x.name });
      const b = bbox(it);
      if (!b) continue;
      if (b.x1 < 0 || b.y1 < 0 || b.x0 > W || b.y0 > H) {
        const band = 5 * px * dpr, len = 6 * px * dpr;
        const cx = Math.min(W, Math.max(0, b.x0)), cx1 = Math.min(W, Math.max(0, b.x1));
        const cy = Math.min(H, Math.max(0, b.y0)), cy1 = Math.min(H, Math.max(0, b.y1));
        const x0 = b.x1 < 0 ? 0 : b.x0 > W ? W - band : Math.min(cx, W - len);
        const y0 = b.y1 < 0 ? 0 : b.y0 > H ? H - band : Math.min(cy, H - len);
        const w1 = b.x1 < 0 || b.x0 > W ? band : Math.max(len, cx1 - cx);
        const h1 = b.y1 < 0 || b.y0 > H ? band : Math.max(len, cy1 - cy);
        ctx.fillStyle = WARN_COLOR;
        ctx.fillRect(x0, y0, w1, h1);
      } else if (o) this.outline(ctx, o, WARN_COLOR, 3 * px * dpr);
      else this.outlineRaw(ctx, it, WARN_COLOR, 3 * px * dpr);
    }
    const w = this.validation.where;
    if (w && (w.kind === 'object' || w.kind === 'block')) {
      const o = find(w.kind, w.name);
      const it = this.item({ kind: w.kind, name: w.name });
      ctx.setLineDash([6 * px * dpr, 4 * px * dpr]);
      if (o) this.outline(ctx, o, '#d3261d', 3 * px * dpr);
      else if (it) this.outlineRaw(ctx, it, '#d3261d', 3 * px * dpr);
      ctx.setLineDash([]);
    }
    const it = this.item();
    if (it && this.sel.kind === 'tool') {
      const t = this.toolObj;
      v.drawGhost({ polys: this.doc.tools[t.name].filter((q) => ptsOk(q) && q.length >= 3), x: t.cx, y: t.cy, valid: true });
      ctx.strokeStyle = '#b57800';
      ctx.lineWidth = 1.5 * px * dpr;
      const c = 8 * this.unitsPerCss();
      ctx.beginPath();
      ctx.moveTo(t.cx - c, t.cy); ctx.lineTo(t.cx + c, t.cy); ctx.moveTo(t.cx, t.cy - c); ctx.lineTo(t.cx, t.cy + c);
      ctx.stroke();
    }
    if (it) {
      const b = bbox(it);
      if (b) {
        ctx.setLineDash([5 * px * dpr, 4 * px * dpr]);
        ctx.strokeStyle = '#f0a81c';
        ctx.lineWidth = 1.5 * px * dpr;
        ctx.strokeRect(b.x0, b.y0, b.w, b.h);
        ctx.setLineDash([]);
        const hs = HANDLE_CSS * this.unitsPerCss();
        for (const h of this.handles(it)) {
          ctx.beginPath();
          if (h.kind === 'vertex') ctx.arc(h.x, h.y, hs * 0.38, 0, 2 * Math.PI);
          else if (h.kind === 'rotate') {
            ctx.moveTo(b.cx, b.y1);
            ctx.lineTo(h.x, h.y - hs / 2);
            ctx.strokeStyle = '#f0a81c';
            ctx.stroke();
            ctx.beginPath();
            ctx.arc(h.x, h.y, hs / 2, 0, 2 * Math.PI);
          } else ctx.rect(h.x - hs / 2, h.y - hs / 2, hs, hs);
          ctx.fillStyle = h.kind === 'vertex' ? '#f0a81c' : '#fff';
          ctx.fill();
          ctx.strokeStyle = '#b57800';
          ctx.lineWidth = px * dpr;
          ctx.stroke();
        }
      }
    }
  }

  outline(ctx, o, color, lw) {
    ctx.strokeStyle = color;
    ctx.lineWidth = lw;
    const polys = o.points ? [o.points] : [...o.shapes.filter((s) => s.type === 'polygon').map((s) => s.points), ...(o.region ? [o.region] : [])];
    for (const q of polys) {
      ctx.beginPath();
      q.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      ctx.closePath();
      ctx.stroke();
    }
    for (const s of o.shapes ?? []) {
      if (s.type !== 'circle') continue;
      ctx.beginPath();
      ctx.arc(s.center[0], s.center[1], s.radius, 0, 2 * Math.PI);
      ctx.stroke();
    }
  }

  /** The outline of an object the renderer could not draw (e.g. a radius of 0). */
  outlineRaw(ctx, it, color, lw) {
    ctx.strokeStyle = color;
    ctx.lineWidth = lw;
    for (const l of pointLists(it)) {
      ctx.beginPath();
      if (l.length === 1) ctx.arc(l[0][0], l[0][1], Math.max(10 * this.unitsPerCss(), num(it.radius)), 0, 2 * Math.PI);
      else l.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      ctx.closePath();
      ctx.stroke();
    }
  }

  // ----- panels -----------------------------------------------------------------------------

  rebuildPanels() {
    this.shownVerdict = null;
    this.renderList();
    this.renderProps();
    this.renderLevel();
    this.markInvalid();
    if (this.undoBtn) {
      this.undoBtn.disabled = !this.undoStack.length;
      this.redoBtn.disabled = !this.redoStack.length;
    }
  }

  renderList() {
    const w = isObj(this.doc?.world) ? this.doc.world : {};
    const toolNames = Object.keys(isObj(this.doc?.tools) ? this.doc.tools : {});
    const items = [...entries(w.objects).map(([n, o]) => ['object', n, o?.type ?? '?']), ...entries(w.blocks).map(([n]) => ['block', n, 'Blocker']),
      ...toolNames.map((n) => ['tool', n, 'Tool'])];
    this.listEl.replaceChildren(...items.map(([kind, name, type]) => {
      const li = el('li', { dataset: { kind, name }, class: this.sel?.kind === kind && this.sel?.name === name ? 'selected' : '' },
        el('button', { type: 'button', class: 'link', onclick: () => this.select({ kind, name }) }, name), el('span', { class: 'type' }, type));
      return li;
    }));
  }

  /** Fields: `[label, {get, set, type, field, ...}]`; `sync` keeps the inputs up to date during a drag. */
  fields(scope, list) {
    const box = el('div', { class: 'fields', dataset: { scope } });
    const syncs = [];
    for (const f of list) {
      if (f.heading) {
        box.append(el('h4', {}, f.heading));
        continue;
      }
      let input;
      const id = `studio-f-${scope.replace(/[^a-z0-9]/gi, '_')}-${f.id}`;
      const commit = f.commit ?? ((value) => this.edit(() => f.set(value)));
      if (f.type === 'check') {
        input = el('input', { type: 'checkbox', id, onchange: () => commit(input.checked) });
        syncs.push(() => { input.checked = !!f.get(); });
      } else if (f.type === 'select') {
        input = el('select', { id, onchange: () => commit(input.value) }, f.options.map((o) => el('option', { value: o }, o)));
        syncs.push(() => { input.value = f.get() ?? ''; });
      } else if (f.type === 'json' || f.type === 'area') {
        input = el('textarea', { id, rows: f.rows ?? 3, spellcheck: 'false', onchange: () => {
          let v = input.value;
          if (f.type === 'json') {
            try {
              v = JSON.parse(input.value);
            } catch (e) {
              input.classList.add('invalid');
              input.title = `Not JSON: ${e.message}`;
              return;
            }
          }
          input.classList.remove('invalid');
          commit(v);
        } });
        syncs.push(() => {
          const text = f.type === 'json' ? serialize(f.get()) : (f.get() ?? '');
          if (document.activeElement !== input && input.value !== text) input.value = text;
        });
      } else {
        const isNum = f.type === 'number';
        input = el('input', { id, type: isNum ? 'number' : 'text', step: isNum ? (f.step ?? 'any') : undefined, list: f.list,
          placeholder: f.placeholder, onchange: () => {
            if (isNum) {
              if (input.value.trim() === '') {
                if (f.optional) commit(undefined);
                else syncs.forEach((s) => s());
                return;
              }
              const v = Number(input.value);
              if (!Number.isFinite(v)) return;
              commit(v);
            } else commit(input.value);
          } });
        syncs.push(() => {
          const v = f.get();
          const text = v === undefined || v === null ? '' : (isNum ? String(round(num(v), 3)) : String(v));
          if (document.activeElement !== input && input.value !== text) input.value = text;
        });
      }
      input.setAttribute('aria-label', f.label);
      input.dataset.key = f.id;
      const row = el('label', { class: `field ${f.type ?? 'text'}`, for: id, dataset: { field: f.field ?? f.id } }, el('span', {}, f.label), input);
      if (f.note) row.append(el('small', {}, f.note));
      box.append(row);
    }
    for (const s of syncs) s();
    return { box, sync: () => syncs.forEach((s) => s()) };
  }

  renderProps() {
    const o = this.item();
    const box = this.propsEl;
    if (!o) {
      box.replaceChildren(el('h3', {}, 'Nothing selected'), el('p', { class: 'note' },
        'Click an object to select it; drag to move it, its corners to resize (Shift: keep the proportions), the round handle to rotate, ',
        'its dots to move a vertex (Alt+drag where a dot sits on a corner). ',
        'Keys: Delete, Ctrl+D duplicate, arrows nudge (Shift: 10 px), Ctrl+Z / Ctrl+Shift+Z, G toggles snapping.'));
      this.propSync = null;
      return;
    }
    const sel = this.sel;
    if (sel.kind === 'tool') return this.renderToolProps(sel);
    const cur = () => this.item(sel);
    const put = (key, value) => {
      const it = cur();
      if (value === undefined) delete it[key];
      else this.setItem(sel, withKey(it, key, value));
    };
    const isBlock = sel.kind === 'block';
    const type = isBlock ? 'Blocker' : o.type;
    const dflt = isObj(this.doc.world.defaults) ? this.doc.world.defaults : {};
    const f = [];
    f.push({ id: 'name', label: 'Name', get: () => sel.name, commit: (v) => this.rename(sel, v), field: 'name' });
    if (!isBlock) f.push({ id: 'type', label: 'Type', type: 'select', options: ['Poly', 'Ball', 'Compound', 'Container', 'Goal'], get: () => cur().type, set: (v) => this.setItem(sel, this.convert(cur(), v)), field: 'type' });
    const b0 = () => bbox(cur()) ?? { cx: 0, cy: 0, w: 0, h: 0 };
    const moveTo = (axis, v) => {
      const it = cur(), from = structuredClone(it), b = b0();
      const d = v - (axis === 0 ? b.cx : b.cy);
      mapPoints(it, from, ([x, y]) => (axis === 0 ? [x + d, y] : [x, y + d]));
    };
    const resize = (axis, v) => {
      const it = cur(), from = structuredClone(it), b = b0();
      const s = (axis === 0 ? b.w : b.h) ? Math.max(0.01, v) / (axis === 0 ? b.w : b.h) : 1;
      mapPoints(it, from, ([x, y]) => (axis === 0 ? [b.cx + (x - b.cx) * s, y] : [x, b.cy + (y - b.cy) * s]));
    };
    f.push({ id: 'x', label: 'x (centre)', type: 'number', get: () => b0().cx, set: (v) => moveTo(0, v), field: 'position vertices polys points' });
    f.push({ id: 'y', label: 'y (centre)', type: 'number', get: () => b0().cy, set: (v) => moveTo(1, v), field: 'position vertices polys points' });
    if (o.type === 'Ball' && !isBlock) {
      f.push({ id: 'radius', label: 'Radius', type: 'number', get: () => cur().radius, set: (v) => put('radius', v) });
    } else {
      f.push({ id: 'w', label: 'Width', type: 'number', get: () => b0().w, set: (v) => resize(0, v), field: 'vertices polys points' });
      f.push({ id: 'h', label: 'Height', type: 'number', get: () => b0().h, set: (v) => resize(1, v), field: 'vertices polys points' });
      f.push({ id: 'rotate', label: 'Rotate by (°)', type: 'number', get: () => 0, set: (v) => {
        const it = cur(), from = structuredClone(it), b = b0(), a = (v * Math.PI) / 180, c = Math.cos(a), s = Math.sin(a);
        mapPoints(it, from, ([x, y]) => [b.cx + (x - b.cx) * c - (y - b.cy) * s, b.cy + (x - b.cx) * s + (y - b.cy) * c]);
      }, field: 'vertices polys points', note: 'counter-clockwise, about the centre' });
    }
    if (o.type === 'Container' && !isBlock) {
      f.push({ id: 'width', label: 'Wall width', type: 'number', get: () => cur().width, set: (v) => put('width', v) });
      f.push({ id: 'innerColor', label: 'Inner colour', list: 'studio-colours', get: () => cur().innerColor ?? '', set: (v) => put('innerColor', v || null) });
      f.push({ id: 'outerColor', label: 'Outer colour', list: 'studio-colours', get: () => cur().outerColor ?? '', set: (v) => put('outerColor', v || null) });
    }
    f.push({ id: 'color', label: 'Colour', list: 'studio-colours', get: () => cur().color ?? '', set: (v) => put('color', v || null),
      note: isBlock ? 'grey: forbidden region' : 'red: the goal object; black: static; blue: dynamic' });
    if (!isBlock && o.type !== 'Goal') {
      f.push({ heading: 'Physics' });
      f.push({ id: 'static', label: 'Static (density 0)', type: 'check', get: () => num(cur().density ?? dflt.density, 1) === 0, set: (v) => {
        const it = cur();
        if (v) {
          this.savedDensity.set(sel.name, it.density);
          put('density', 0);
        } else {
          const back = this.savedDensity.get(sel.name);
          put('density', back !== undefined && num(back) !== 0 ? back : (num(dflt.density, 1) || 1));
        }
      }, field: 'density' });
      for (const [key, label] of [['density', 'Density'], ['friction', 'Friction'], ['elasticity', 'Elasticity']]) {
        f.push({ id: key, label, type: 'number', optional: true, placeholder: `default ${dflt[key] ?? ''}`, get: () => cur()[key], set: (v) => put(key, v) });
      }
      f.push({ id: 'velocity', label: 'Initial velocity [vx, vy]', type: 'json', rows: 1, get: () => cur().velocity ?? null, set: (v) => put('velocity', v === null ? undefined : v) });
    }
    const geomKey = o.type === 'Ball' && !isBlock ? 'position' : o.type === 'Compound' ? 'polys' : o.type === 'Container' ? 'points' : 'vertices';
    f.push({ heading: 'Geometry and raw JSON' });
    f.push({ id: geomKey, label: { position: 'Position [x, y]', polys: 'Polygons [[[x, y], …], …]', points: 'Points [[x, y], …]', vertices: 'Vertices [[x, y], …]' }[geomKey],
      type: 'json', rows: geomKey === 'position' ? 1 : 3, get: () => cur()[geomKey], set: (v) => put(geomKey, v) });
    f.push({ id: 'raw', label: 'The whole entry (JSON)', type: 'json', rows: 4, get: () => cur(), set: (v) => { if (isObj(v)) this.setItem(sel, v); }, field: '' });
    const { box: fbox, sync } = this.fields('item', f);
    box.replaceChildren(el('h3', {}, `${sel.name} `, el('span', { class: 'type' }, type)), fbox,
      el('datalist', { id: 'studio-colours' }, Object.keys(PALETTE).map((c) => el('option', { value: c }))));
    this.propSync = sync;
  }

  /** The panel of a tool edited on the scene: its size, a rotation, its polygons. */
  renderToolProps(sel) {
    const cur = () => this.item(sel);
    const t = () => this.toolObj;
    const b0 = () => bbox(cur()) ?? { cx: 0, cy: 0, w: 0, h: 0 };
    const f = [
      { id: 'x', label: 'Centre x (from the placement point)', type: 'number', get: () => b0().cx - t().cx, set: (v) => {
        const it = cur(), from = structuredClone(it), d = v - (b0().cx - t().cx);
        mapPoints(it, from, ([x, y]) => [x + d, y]);
      }, field: 'polys' },
      { id: 'y', label: 'Centre y', type: 'number', get: () => b0().cy - t().cy, set: (v) => {
        const it = cur(), from = structuredClone(it), d = v - (b0().cy - t().cy);
        mapPoints(it, from, ([x, y]) => [x, y + d]);
      }, field: 'polys' },
      { id: 'w', label: 'Width', type: 'number', get: () => b0().w, set: (v) => {
        const it = cur(), from = structuredClone(it), b = b0(), k = b.w ? Math.max(0.01, v) / b.w : 1;
        mapPoints(it, from, ([x, y]) => [b.cx + (x - b.cx) * k, y]);
      }, field: 'polys' },
      { id: 'h', label: 'Height', type: 'number', get: () => b0().h, set: (v) => {
        const it = cur(), from = structuredClone(it), b = b0(), k = b.h ? Math.max(0.01, v) / b.h : 1;
        mapPoints(it, from, ([x, y]) => [x, b.cy + (y - b.cy) * k]);
      }, field: 'polys' },
      { id: 'rotate', label: 'Rotate by (°)', type: 'number', get: () => 0, set: (v) => {
        const it = cur(), from = structuredClone(it), a = (v * Math.PI) / 180, c = Math.cos(a), s = Math.sin(a), o = t();
        mapPoints(it, from, ([x, y]) => [o.cx + (x - o.cx) * c - (y - o.cy) * s, o.cy + (x - o.cx) * s + (y - o.cy) * c]);
      }, field: 'polys', note: 'about the placement point' },
      { id: 'polys', label: 'Polygons relative to the placement point (JSON)', type: 'json', rows: 4,
        get: () => this.doc.tools[sel.name], set: (v) => { this.doc.tools[sel.name] = v; this.toolObj = null; }, field: 'polys' },
    ];
    const { box: fbox, sync } = this.fields(`tool:${sel.name}`, f);
    this.propsEl.replaceChildren(el('h3', {}, `${sel.name} `, el('span', { class: 'type' }, 'Tool, shown at the scene\'s centre (+: the placement point)')),
      fbox, el('button', { type: 'button', class: 'secondary', onclick: () => this.select(null) }, 'Done'));
    this.propSync = sync;
  }

  /** Another type for an object, keeping its place, colour, material and size. */
  convert(o, type) {
    if (o.type === type) return o;
    const b = bbox(o) ?? { cx: 300, cy: 300, w: 40, h: 40 };
    const n = newObject(type === 'Poly' ? 'Poly' : type, Math.round(b.cx), Math.round(b.cy));
    const out = { type };
    for (const k of ['color', 'density', 'friction', 'elasticity', 'velocity']) if (k in o) out[k] = o[k];
    if (type === 'Goal') { out.color = o.color === 'black' || o.color === 'blue' || o.color === undefined ? 'green' : o.color; out.density = 0; }
    if (type === 'Ball') {
      out.position = [round(b.cx), round(b.cy)];
      out.radius = Math.max(1, round(Math.min(b.w, b.h) / 2)) || 15;
    } else if (type === 'Compound') {
      out.polys = o.type === 'Poly' || o.type === 'Goal' ? [o.vertices] : n.polys;
    } else if (type === 'Container') {
      out.points = n.points;
      out.width = 10;
      out.innerColor = 'green';
      out.outerColor = typeof o.color === 'string' ? o.color : 'black';
    } else {
      out.vertices = o.type === 'Poly' || o.type === 'Goal' ? o.vertices : o.type === 'Ball' || !b.w ? rect(round(b.cx), round(b.cy), b.w || 40, b.h || 40) : rect(round(b.cx), round(b.cy), round(b.w), round(b.h));
    }
    let res = {};
    for (const k of Object.keys(out)) res = withKey(res, k, out[k]);
    return res;
  }

  syncPanel() {
    this.propSync?.();
  }

  renderLevel() {
    const doc = this.doc;
    const w = () => this.world();
    const box = this.levelEl;
    const objNames = Object.keys(isObj(doc.world?.objects) ? doc.world.objects : {});
    const regions = objNames.filter((n) => ['Goal', 'Container'].includes(doc.world.objects[n]?.type));
    const g = () => (isObj(w().gcond) ? w().gcond : (w().gcond = { type: 'SpecificInGoal', goal: '', obj: '', duration: 2 }));
    const gget = () => (isObj(doc.world?.gcond) ? doc.world.gcond : {});
    const setG = (key, v) => { w().gcond = withKeyG(g(), key, v); };
    const dflt = () => (isObj(w().defaults) ? w().defaults : (w().defaults = {}));
    const lv = [
      { id: 'file', label: 'File name', get: () => this.file, set: (v) => { this.file = /\.json$/i.test(v.trim()) ? v.trim() : `${v.trim() || 'MyLevel'}.json`; }, field: 'file' },
      { id: 'sucText', label: 'Goal text (sucText)', get: () => doc.sucText ?? '', set: (v) => { doc.sucText = v; }, field: 'sucText' },
      { id: 'dimw', label: 'Scene width', type: 'number', get: () => doc.world?.dims?.[0], set: (v) => { w().dims = [v, w().dims?.[1] ?? 600]; }, field: 'world.dims' },
      { id: 'dimh', label: 'Scene height', type: 'number', get: () => doc.world?.dims?.[1], set: (v) => { w().dims = [w().dims?.[0] ?? 600, v]; }, field: 'world.dims' },
      { id: 'gravity', label: 'Gravity (px/s²)', type: 'number', get: () => doc.world?.gravity, set: (v) => { w().gravity = v; }, field: 'world.gravity' },
      { id: 'ddensity', label: 'Default density', type: 'number', get: () => doc.world?.defaults?.density, set: (v) => { dflt().density = v; }, field: 'world.defaults' },
      { id: 'dfriction', label: 'Default friction', type: 'number', get: () => doc.world?.defaults?.friction, set: (v) => { dflt().friction = v; }, field: 'world.defaults' },
      { id: 'delasticity', label: 'Default elasticity', type: 'number', get: () => doc.world?.defaults?.elasticity, set: (v) => { dflt().elasticity = v; }, field: 'world.defaults' },
    ];
    const { box: lbox } = this.fields('level', lv);
    const gt = gget().type;
    const gf = [
      { heading: 'Goal condition' },
      { id: 'type', label: 'Condition', type: 'select', options: GOAL_TYPES, get: () => gget().type, set: (v) => { w().gcond = goalOfType(g(), v); } },
      { id: 'goal', label: gt === 'SpecificTouch' ? 'Object to touch' : 'Goal region', type: 'select', options: ['', ...(gt === 'SpecificTouch' ? objNames : regions)], get: () => gget().goal, set: (v) => setG('goal', v) },
    ];
    if (gt === 'SpecificInGoal' || gt === 'SpecificTouch') {
      gf.push({ id: 'obj', label: 'Object', type: 'select', options: ['', ...objNames, PLACED], get: () => gget().obj, set: (v) => setG('obj', v) });
    } else if (gt === 'ManyInGoal') {
      gf.push({ id: 'objlist', label: 'Objects (JSON list of names)', type: 'json', rows: 1, get: () => gget().objlist ?? [], set: (v) => setG('objlist', v) });
    } else {
      gf.push({ id: 'exclusions', label: 'Except (JSON list of names)', type: 'json', rows: 1, get: () => gget().exclusions ?? [], set: (v) => setG('exclusions', v) });
    }
    gf.push({ id: 'duration', label: 'Duration (s)', type: 'number', get: () => gget().duration, set: (v) => setG('duration', v) });
    const { box: gbox } = this.fields('gcond', gf);
    const tools = el('div', { class: 'studio-tools' }, el('h4', {}, 'Tools'));
    const names = Array.isArray(doc.toolNames) ? doc.toolNames : Object.keys(isObj(doc.tools) ? doc.tools : {});
    const tileWorld = toolTileWorldSize(names.map((n) => ({ polys: (doc.tools?.[n] ?? []).filter(ptsOk) })));
    for (const name of names) {
      const tf = [
        { id: 'polys', label: `${name}: polygons relative to the placement point`, type: 'json', rows: 3, get: () => doc.tools?.[name] ?? [], set: (v) => {
          if (!isObj(doc.tools)) doc.tools = {};
          doc.tools[name] = v;
        }, field: 'polys' },
        { id: 'preset', label: 'Preset', type: 'select', options: ['', ...Object.keys(TOOL_PRESETS)], get: () => '', set: (v) => {
          if (v && TOOL_PRESETS[v]) doc.tools[name] = structuredClone(TOOL_PRESETS[v]);
        }, field: 'preset' },
      ];
      const { box: tbox } = this.fields(`tool:${name}`, tf);
      const tile = el('canvas', { class: 'tool-tile' });
      const polys = (doc.tools?.[name] ?? []).filter((p) => ptsOk(p) && p.length >= 3);
      try {
        drawToolTile(tile, polys, tileWorld, 64, window.devicePixelRatio || 1, { selected: false, disabled: false });
      } catch { /* a tool that cannot be drawn: the parser names it */ }
      const editBtn = el('button', { type: 'button', class: 'link', dataset: { editTool: name }, onclick: () => this.select({ kind: 'tool', name }) }, 'Edit on the scene');
      tools.append(el('div', { class: 'studio-tool', dataset: { tool: name } }, el('div', { class: 'tile-col' }, tile, editBtn), tbox));
    }
    box.replaceChildren(lbox, gbox, tools);
  }

  // ----- export and trying the level -------------------------------------------------------

  exportFile() {
    this.refresh();
    if (!this.validation.ok) {
      this.flash('The level is invalid: fix the error before exporting.');
      return null;
    }
    const text = this.text();
    const a = el('a', { href: URL.createObjectURL(new Blob([text], { type: 'application/json' })), download: this.file });
    document.body.append(a);
    a.click();
    a.remove();
    setTimeout(() => URL.revokeObjectURL(a.href), 10000);
    return text;
  }

  /** The page's free play (or watch mode) on the edited file, in a new tab: the file is kept
   * in localStorage under a key of its own and read as `?levelUrl=studio-level/FILE` there
   * (see `hook`; the pages' Content-Security-Policy allows no blob: or data: fetches). */
  tryIt(watch) {
    this.refresh();
    if (!this.validation.ok) {
      this.flash('The level is invalid: fix the error before trying it.');
      return null;
    }
    const key = `${Date.now().toString(36)}${Math.random().toString(36).slice(2, 8)}`;
    try {
      // Keep the last few, so that reloading a recent Play tab still works.
      const old = Object.keys(localStorage).filter((k) => k.startsWith(TRY_PREFIX)).sort();
      for (const k of old.slice(0, Math.max(0, old.length - 4))) localStorage.removeItem(k);
      localStorage.setItem(TRY_PREFIX + key, this.text());
    } catch (e) {
      this.flash(`The browser's storage refused the level (${e.message}); export it and open it with ?levelUrl= instead.`);
      return null;
    }
    const url = new URL(location.pathname, location.href);
    if (watch) url.searchParams.set('watch', '1');
    url.searchParams.set('studio', key);
    url.searchParams.set('levelUrl', `${TRY_PATH}${encodeURIComponent(this.file)}`);
    window.open(url.href, '_blank');
    return url.href;
  }

  pasteDialog() {
    const ta = el('textarea', { id: 'studio-paste-text', rows: 12, spellcheck: 'false', placeholder: 'Paste the level file\'s JSON here' });
    const dlg = el('dialog', { id: 'studio-paste-dialog', class: 'studio-dialog' },
      el('h3', {}, 'Paste a level file'), ta,
      el('div', { class: 'buttons' },
        el('button', { type: 'button', class: 'primary', id: 'studio-paste-ok', onclick: () => { if (this.importText(ta.value, 'pasted.json')) dlg.close(); } }, 'Load'),
        el('button', { type: 'button', class: 'secondary', onclick: () => dlg.close() }, 'Cancel')));
    dlg.addEventListener('close', () => dlg.remove());
    document.body.append(dlg);
    dlg.showModal();
    ta.focus();
  }

  // ----- the solution map -------------------------------------------------------------------

  buildMapPanel() {
    this.mapStep = el('input', { id: 'studio-map-step', type: 'number', min: '1', step: '1', value: String(Number(this.params.get('mapStep')) || 10), 'aria-label': 'Grid step (px)' });
    this.mapWorkers = el('input', { id: 'studio-map-workers', type: 'number', min: '1', max: '64', step: '1', value: String(navigator.hardwareConcurrency || 2), 'aria-label': 'Workers' });
    this.mapRun = el('button', { id: 'studio-map-run', type: 'button', class: 'primary', onclick: () => this.guard(() => this.runMap()) }, 'Compute');
    this.mapCancel = el('button', { id: 'studio-map-cancel', type: 'button', class: 'secondary', disabled: true, onclick: () => this.cancelMap() }, 'Cancel');
    this.mapProgress = el('progress', { id: 'studio-map-progress', max: '1', value: '0' });
    this.mapInfo = el('div', { id: 'studio-map-info', class: 'note' }, 'Every tool at every grid point (as vtools grid): valid placements and the fraction that solve.');
    this.mapTable = el('table', { id: 'studio-map-table', class: 'studio-table' });
    this.mapLayers = el('div', { id: 'studio-map-layers', class: 'studio-layers', role: 'radiogroup' });
    this.mapEl.append(el('div', { class: 'row' }, el('label', {}, 'Step ', this.mapStep, ' px'), el('label', {}, 'Workers ', this.mapWorkers), this.mapRun, this.mapCancel),
      this.mapProgress, this.mapInfo, this.mapTable, this.mapLayers);
  }

  runMap() {
    this.refresh();
    if (!this.validation.ok) {
      this.flash('The level is invalid: fix the error before computing its map.');
      return;
    }
    if (this.job) return;
    const step = Number(this.mapStep.value);
    if (!(step > 0)) throw new Error('the grid step must be positive');
    const file = this.file, json = this.text();
    const xy = this.wasm.gridPoints(file, json, step);
    const n = xy.length / 2;
    const tools = this.wasm.validateLevel(file, json).tools;
    const map = { step, file, json, xy, n, tools, results: Object.fromEntries(tools.map((t) => [t, new Uint8Array(n)])), done: 0, total: n * tools.length,
      t0: performance.now(), finished: false, stale: false };
    this.map = map;
    const queue = [];
    for (const t of tools) for (let i = 0; i < n; i += CHUNK) queue.push({ tool: t, from: i, to: Math.min(n, i + CHUNK) });
    const workers = Math.max(1, Math.min(64, Math.floor(Number(this.mapWorkers.value)) || navigator.hardwareConcurrency || 2));
    const job = { map, queue, pool: [], live: 0 };
    this.job = job;
    this.mapRun.disabled = true;
    this.mapCancel.disabled = false;
    this.mapLayer = this.mapLayer || 'all';
    const feed = (w) => {
      const c = queue.shift();
      if (!c) {
        w.terminate();
        job.live--;
        if (job.live === 0) this.finishMap(job);
        return;
      }
      w.postMessage({ type: 'chunk', file, json, tool: c.tool, from: c.from, xy: xy.slice(2 * c.from, 2 * c.to) });
    };
    for (let i = 0; i < workers; i++) {
      const w = new Worker(new URL('./studio-worker.js', import.meta.url), { type: 'module' });
      job.pool.push(w);
      job.live++;
      w.onmessage = (e) => {
        if (this.job !== job) return;
        const m = e.data;
        if (m.type === 'error') {
          this.cancelMap();
          this.mapInfo.textContent = `The solution map failed: ${m.message}`;
          return;
        }
        if (m.type !== 'chunk') return;
        map.results[m.tool].set(m.result, m.from);
        map.done += m.result.length;
        this.mapProgress.value = map.done / map.total;
        this.renderMap();
        this.dirty = true;
        feed(w);
      };
      w.onerror = (e) => {
        if (this.job !== job) return;
        this.cancelMap();
        this.mapInfo.textContent = `The solution map failed: ${e.message ?? 'a worker crashed'}`;
      };
      feed(w);
    }
    this.renderMap();
  }

  finishMap(job) {
    job.map.finished = true;
    job.map.ms = performance.now() - job.map.t0;
    this.job = null;
    this.mapRun.disabled = !this.validation.ok;
    this.mapCancel.disabled = true;
    this.mapEl.dataset.state = 'done';
    this.renderMap();
    this.dirty = true;
  }

  cancelMap() {
    const job = this.job;
    if (!job) return;
    for (const w of job.pool) w.terminate();
    this.job = null;
    job.map.cancelled = true;
    this.mapRun.disabled = !this.validation.ok;
    this.mapCancel.disabled = true;
    this.mapEl.dataset.state = 'cancelled';
    this.renderMap();
  }

  /** Per tool `{valid, solved, p}` over the points computed so far (`vtools grid`'s count). */
  mapSummary() {
    const m = this.map;
    if (!m) return null;
    const out = {};
    for (const t of m.tools) {
      let valid = 0, solved = 0;
      for (const r of m.results[t]) { if (r) valid++; if (r === 2) solved++; }
      out[t] = { valid, solved, p: valid ? solved / valid : 0 };
    }
    return out;
  }

  renderMap() {
    const m = this.map;
    if (!m) {
      this.mapTable.replaceChildren();
      this.mapLayers.replaceChildren();
      return;
    }
    const s = this.mapSummary();
    const status = m.finished ? `done in ${(m.ms / 1000).toFixed(1)} s` : m.cancelled ? 'cancelled' : `${m.done} of ${m.total} placements`;
    this.mapInfo.textContent = `${m.n} points × ${m.tools.length} tools at ${m.step} px: ${status}${m.stale ? ' (the level has changed since: compute again)' : ''}.`;
    this.mapEl.dataset.state = m.finished ? 'done' : m.cancelled ? 'cancelled' : 'running';
    this.mapEl.dataset.stale = String(!!m.stale);
    this.mapTable.replaceChildren(el('thead', {}, el('tr', {}, ['Tool', 'Valid', 'Solved', 'Solve fraction'].map((h) => el('th', {}, h)))),
      el('tbody', {}, m.tools.map((t) => el('tr', { dataset: { tool: t, valid: s[t].valid, solved: s[t].solved, p: s[t].p } },
        el('td', {}, t), el('td', {}, String(s[t].valid)), el('td', {}, String(s[t].solved)), el('td', {}, s[t].p.toFixed(4))))));
    const layers = [['all', 'All tools'], ...m.tools.map((t) => [t, t]), ['off', 'Off']];
    this.mapLayers.replaceChildren(el('span', { class: 'note' }, 'Heat map: '), ...layers.map(([v, label]) => el('button', {
      type: 'button', class: `link${this.mapLayer === v ? ' on' : ''}`, 'aria-pressed': String(this.mapLayer === v), dataset: { layer: v },
      onclick: () => { this.mapLayer = v; this.renderMap(); this.dirty = true; },
    }, label)));
  }

  /** The heat map over the scene: per grid cell, the tools that solve there (All), or one
   * tool's cells (solved: strong, valid but not solving: faint). */
  drawMap(ctx) {
    const m = this.map;
    if (!m || this.mapLayer === 'off') return;
    const h = m.step / 2;
    ctx.globalAlpha = m.stale ? 0.35 : 1;
    if (this.mapLayer === 'all') {
      const shades = [null, 'rgba(255, 196, 0, 0.45)', 'rgba(255, 120, 0, 0.6)', 'rgba(220, 20, 20, 0.7)'];
      for (let i = 0; i < m.n; i++) {
        let c = 0;
        for (const t of m.tools) if (m.results[t][i] === 2) c++;
        if (!c) continue;
        ctx.fillStyle = shades[Math.min(3, c)];
        ctx.fillRect(m.xy[2 * i] - h, m.xy[2 * i + 1] - h, m.step, m.step);
      }
    } else if (m.results[this.mapLayer]) {
      const r = m.results[this.mapLayer];
      for (let i = 0; i < m.n; i++) {
        if (!r[i]) continue;
        ctx.fillStyle = r[i] === 2 ? 'rgba(20, 170, 70, 0.75)' : 'rgba(43, 95, 217, 0.10)';
        ctx.fillRect(m.xy[2 * i] - h, m.xy[2 * i + 1] - h, m.step, m.step);
      }
    }
    ctx.globalAlpha = 1;
  }
}

/** gcond keys in the shipped order (type, goal, obj | objlist | exclusions, duration). */
function withKeyG(g, key, value) {
  const order = ['type', 'goal', 'obj', 'objlist', 'exclusions', 'duration'];
  if (key in g) {
    g[key] = value;
    return g;
  }
  const out = {};
  for (const k of order) if (k === key) out[k] = value; else if (k in g) out[k] = g[k];
  for (const [k, v] of Object.entries(g)) if (!(k in out)) out[k] = v;
  return out;
}

/** The goal condition as another type, keeping its region, object and duration. */
function goalOfType(g, type) {
  if (g.type === type) return g;
  const first = g.obj ?? g.objlist?.[0] ?? '';
  const out = { type, goal: g.goal ?? '' };
  if (type === 'SpecificInGoal' || type === 'SpecificTouch') out.obj = first;
  else if (type === 'ManyInGoal') out.objlist = first ? [first] : [];
  else out.exclusions = [];
  out.duration = g.duration ?? 2;
  return out;
}

function record(buf, v) {
  buf.push(v);
  if (buf.length > 4000) buf.splice(0, buf.length - 4000);
}

/** main.js's hook, after the wasm module is loaded. `?edit=1`: the studio takes the page
 * (returns true). `?studio=KEY` (a Play or Watch tab the studio opened): the level file it
 * stored under KEY answers the page's fetch of `levelUrl` (studio-level/FILE), and the page
 * goes on as free play or watch mode, unchanged (returns false). */
export async function hook(opts) {
  const p = opts.params;
  if (p.has('edit')) {
    await startStudio(opts);
    return true;
  }
  const key = p.get('studio');
  const text = localStorage.getItem(TRY_PREFIX + key);
  if (text == null) throw new Error(`the level studio's level '${key}' is no longer kept in this browser: press Play in the studio again`);
  const target = new URL(p.get('levelUrl') ?? '', location.href).href;
  const fetch0 = window.fetch.bind(window);
  window.fetch = (input, init) => {
    const u = new URL(typeof input === 'string' || input instanceof URL ? input : input.url, location.href).href;
    if (u !== target) return fetch0(input, init);
    return Promise.resolve(new Response(text, { status: 200, headers: { 'content-type': 'application/json' } }));
  };
  return false;
}

/** Boots the studio (main.js calls this for `?edit=1` after loading the wasm module). */
export async function startStudio({ wasm, params, setStatus, fatal, t0 }) {
  const link = document.createElement('link');
  link.rel = 'stylesheet';
  link.href = new URL('./studio.css', import.meta.url).href;
  const css = new Promise((r) => { link.onload = r; link.onerror = r; });
  document.head.append(link);
  await css;
  const studio = new Studio({ wasm, params, onFatal: fatal });
  await studio.start();
  window.vtools = { studio };
  if (document.getElementById('status').dataset.state === 'error') return;
  performance.mark('vtools-ready');
  setStatus('ready', `Level studio ready (${Math.round(performance.now() - (t0 ?? 0))} ms)${studio.restored ? '; the autosaved work was restored' : ''}`);
}
