// @ts-check
/* geometry — where a map's nodes and lanes are, from the map resource's geometry
 * (`GET v1/maps/{id}?include=geometry`: nodes with x/y, arcs with their lengths). The page
 * always asks for it, so nothing here recomputes a grid's layout. Pure functions. */

/** @typedef {import('./types.js').MapResource} MapResource */
/** @typedef {import('./types.js').Geometry} Geometry */
/** @typedef {import('./types.js').Lane} Lane */
/** @typedef {import('./types.js').NodeId} NodeId */

/** The key of a directed arc between node indexes.  @param {number} i @param {number} j */
const arcKey = (i, j) => `${i}|${j}`;

/**
 * Node coordinates, lanes (one per pair of nodes, with the ways it may be driven), the
 * arcs' lengths, the drawing unit and the bounding box. Null when the resource has no nodes.
 * @param {MapResource} m
 * @returns {Geometry | null}
 */
export function buildGeometry(m) {
  const nodes = Array.isArray(m.nodes) ? m.nodes : [];
  if (!nodes.length) return null;
  /** @type {NodeId[]} */ const ids = [];
  /** @type {number[]} */ const xs = [];
  /** @type {number[]} */ const ys = [];
  /** @type {Map<string, number>} */ const byKey = new Map();
  for (const n of nodes) {
    byKey.set(String(n.id), ids.length);
    ids.push(n.id); xs.push(Number(n.x)); ys.push(Number(n.y));
  }
  /** @type {Map<string, Lane>} "i|j" with i < j → the lane */
  const lanes = new Map();
  /** @type {Map<string, number>} */
  const arcLengths = new Map();
  /** @param {number | undefined} a @param {number | undefined} b @param {number} length */
  const addArc = (a, b, length) => {
    if (a === undefined || b === undefined || a === b) return;
    const k = a < b ? arcKey(a, b) : arcKey(b, a);
    let l = lanes.get(k);
    if (!l) { l = { a: Math.min(a, b), b: Math.max(a, b), fwd: false, back: false }; lanes.set(k, l); }
    if (a < b) l.fwd = true; else l.back = true;
    if (Number.isFinite(length) && length > 0) arcLengths.set(arcKey(a, b), length);
  };
  for (const arc of m.arcs || []) {
    const s = byKey.get(String(arc.from));
    const t = byKey.get(String(arc.to));
    const length = Number(arc.length);
    addArc(s, t, length);
    if (arc.two_way) addArc(t, s, length);
  }

  let minX = Infinity; let maxX = -Infinity; let minY = Infinity; let maxY = -Infinity;
  for (let i = 0; i < ids.length; i++) {
    minX = Math.min(minX, xs[i]); maxX = Math.max(maxX, xs[i]);
    minY = Math.min(minY, ys[i]); maxY = Math.max(maxY, ys[i]);
  }
  const grid = m.kind === 'grid' && m.rows && m.cols
    ? { rows: m.rows, cols: m.cols, spacing: Number(m.spacing || 1), blocked: (m.blocked_nodes || []).map(Number) }
    : null;
  // The unit of drawing: the grid spacing, or the typical lane length of a graph.
  let U = grid ? grid.spacing : 0;
  if (!U) {
    const lens = [...lanes.values()].map((l) => Math.hypot(xs[l.a] - xs[l.b], ys[l.a] - ys[l.b]));
    lens.sort((p, q) => p - q);
    U = lens.length ? lens[Math.floor(lens.length / 2)] : Math.max(maxX - minX, maxY - minY, 1) / 10;
    if (!(U > 0)) U = 1;
  }
  if (grid) { // the whole grid, blocked cells at its edges too
    minX = Math.min(minX, 0); minY = Math.min(minY, 0);
    maxX = Math.max(maxX, (grid.cols - 1) * grid.spacing); maxY = Math.max(maxY, (grid.rows - 1) * grid.spacing);
  }
  return {
    ids, xs, ys, byKey, lanes: [...lanes.values()], arcLengths, U, grid,
    bbox: { x: minX - U * 0.7, y: -maxY - U * 1.0, w: maxX - minX + U * 1.4, h: maxY - minY + U * 1.7 },
  };
}

/** Where a grid cell is, by its number (1 = top left, row by row), like the service's
 *  grids: used only to draw the blocked cells, which are not nodes and have no coordinates.
 *  @param {NonNullable<Geometry['grid']>} grid @param {number} n @returns {[number, number]} */
export function cellXY(grid, n) {
  const c = (n - 1) % grid.cols; const r = Math.floor((n - 1) / grid.cols);
  return [c * grid.spacing, (grid.rows - 1 - r) * grid.spacing];
}

/** A node's drawing position (x, -y), or null when the map has no such node.
 *  @param {Geometry | null} g @param {unknown} key @returns {[number, number] | null} */
export function nodeXY(g, key) {
  const i = g ? g.byKey.get(String(key)) : undefined;
  return g && i !== undefined ? [g.xs[i], -g.ys[i]] : null;
}

/** The length of the arc from one node to the next as the map gives it; undefined when the
 *  map has no such arc (or no length for it).  @param {Geometry} g @param {unknown} from @param {unknown} to */
export function arcLength(g, from, to) {
  const i = g.byKey.get(String(from)); const j = g.byKey.get(String(to));
  return i === undefined || j === undefined ? undefined : g.arcLengths.get(arcKey(i, j));
}

/** The index of the node nearest to a drawing point, if within 0.6 of a lane's length.
 *  @param {Geometry | null} g @param {number} mx @param {number} my @returns {number | null} */
export function nearestNode(g, mx, my) {
  if (!g) return null;
  let best = -1; let bestD = Infinity;
  for (let i = 0; i < g.ids.length; i++) {
    const d = Math.hypot(g.xs[i] - mx, -g.ys[i] - my);
    if (d < bestD) { bestD = d; best = i; }
  }
  return best >= 0 && bestD <= g.U * 0.6 ? best : null;
}

/** A node id typed by a user: the map's own id when it has one by that text, else a number
 *  for digits, else the text.  @param {Geometry | null} g @param {unknown} text @returns {NodeId} */
export function parseNode(g, text) {
  const t = String(text).trim();
  const i = g ? g.byKey.get(t) : undefined;
  if (g && i !== undefined) return g.ids[i];
  return /^-?\d+$/.test(t) ? Number(t) : t;
}

/** The distance from point (px, py) to the segment from (ax, ay) to (bx, by).
 *  @param {number} px @param {number} py @param {number} ax @param {number} ay
 *  @param {number} bx @param {number} by */
export function segmentDistance(px, py, ax, ay, bx, by) {
  const dx = bx - ax; const dy = by - ay;
  const l2 = dx * dx + dy * dy;
  const t = l2 > 0 ? Math.min(1, Math.max(0, ((px - ax) * dx + (py - ay) * dy) / l2)) : 0;
  return Math.hypot(px - (ax + t * dx), py - (ay + t * dy));
}

/**
 * What a click at a drawing point hits, for closing: a node when within a quarter of a
 * lane's length of one (its dot and a margin), else the nearest lane when within a quarter
 * of its length; null for neither.
 * @param {Geometry | null} g @param {number} mx @param {number} my
 * @returns {{ node: number } | { lane: Lane } | null} a node by index, or a lane
 */
export function pickAt(g, mx, my) {
  if (!g) return null;
  const i = nearestNode(g, mx, my);
  if (i !== null && Math.hypot(g.xs[i] - mx, -g.ys[i] - my) <= g.U * 0.28) return { node: i };
  /** @type {Lane | null} */ let best = null; let bestD = Infinity;
  for (const l of g.lanes) {
    const d = segmentDistance(mx, my, g.xs[l.a], -g.ys[l.a], g.xs[l.b], -g.ys[l.b]);
    if (d < bestD) { bestD = d; best = l; }
  }
  return best && bestD <= g.U * 0.25 ? { lane: best } : null;
}
