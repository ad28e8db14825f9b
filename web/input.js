// Pointer input on the scene canvas: mouse, pen and touch through Pointer Events, mapped to
// world coordinates (px, y up). The mapping is exact at 1 CSS px per world unit (`?scale=1`):
// the pixel (i, j) from the canvas' top-left corner is the world point (i, height - j).

/** World coordinates of a client (CSS px) point over `canvas` showing a `width` x `height` scene. */
export function clientToWorld(canvas, width, height, clientX, clientY) {
  const r = canvas.getBoundingClientRect();
  return {
    x: ((clientX - r.left) * width) / r.width,
    y: height - ((clientY - r.top) * height) / r.height,
  };
}

/** Client coordinates of a world point (the inverse of clientToWorld). */
export function worldToClient(canvas, width, height, x, y) {
  const r = canvas.getBoundingClientRect();
  return { x: r.left + (x * r.width) / width, y: r.top + ((height - y) * r.height) / height };
}

/**
 * Reports `move(x, y)` while a pointer is over the canvas (hover for mice, drag for touch),
 * `leave()` when it goes, and `place(x, y)` when a press that started on the canvas is
 * released on it. Placing on release lets touch users slide the ghost into position first.
 */
export class PointerInput {
  constructor(canvas, getSize, { move, leave, place }) {
    this.canvas = canvas;
    this.getSize = getSize;
    this.handlers = { move, leave, place };
    this.pressed = null;
    this.listeners = [];
    const on = (type, fn) => {
      canvas.addEventListener(type, fn);
      this.listeners.push([type, fn]);
    };
    const world = (e) => {
      const { width, height } = this.getSize();
      return clientToWorld(canvas, width, height, e.clientX, e.clientY);
    };
    const inside = (e) => {
      const r = canvas.getBoundingClientRect();
      return e.clientX >= r.left && e.clientX < r.right && e.clientY >= r.top && e.clientY < r.bottom;
    };
    on('pointermove', (e) => {
      if (!e.isPrimary) return;
      if (!inside(e)) return this.handlers.leave();
      const p = world(e);
      this.handlers.move(p.x, p.y);
    });
    on('pointerdown', (e) => {
      if (!e.isPrimary || (e.pointerType === 'mouse' && e.button !== 0)) return;
      this.pressed = e.pointerId;
      // Keep receiving the drag even if the finger slides off the canvas edge.
      canvas.setPointerCapture?.(e.pointerId);
      const p = world(e);
      this.handlers.move(p.x, p.y);
      e.preventDefault();
    });
    on('pointerup', (e) => {
      if (this.pressed !== e.pointerId) return;
      this.pressed = null;
      if (!inside(e)) return this.handlers.leave();
      const p = world(e);
      this.handlers.place(p.x, p.y);
    });
    on('pointercancel', () => {
      this.pressed = null;
      this.handlers.leave();
    });
    on('pointerleave', (e) => {
      if (this.pressed == null && e.pointerType === 'mouse') this.handlers.leave();
    });
  }

  dispose() {
    for (const [type, fn] of this.listeners) this.canvas.removeEventListener(type, fn);
    this.listeners = [];
  }
}
