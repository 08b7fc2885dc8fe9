// @ts-check
/* closures — the map's closures the page knows (nodes and lanes closed to traffic for a
 * time, `v1/maps/{id}/closures`), indexed by id, by closed node and by closed lane; and the
 * words and request bodies about them. Pure (no DOM): `node --test` imports it. Only
 * store.js changes the instance it owns; views read it. */

/** @typedef {import('./types.js').Closure} Closure */
/** @typedef {import('./types.js').NodeId} NodeId */

/** The key of a lane between two nodes, either way round: "3|4" for 3–4 and 4–3.
 *  @param {unknown} a @param {unknown} b */
export function laneKey(a, b) {
  const x = String(a); const y = String(b);
  return x.localeCompare(y, undefined, { numeric: true }) <= 0 ? `${x}|${y}` : `${y}|${x}`;
}

export class ClosureStore {
  constructor() {
    /** @type {Map<string, Closure>} */ this.byId = new Map();
    /** @type {Map<string, Set<string>>} node key → closure ids */ this.byNode = new Map();
    /** @type {Map<string, Set<string>>} lane key → closure ids */ this.byLane = new Map();
  }

  clear() { this.byId.clear(); this.byNode.clear(); this.byLane.clear(); }

  get size() { return this.byId.size; }

  /** @param {string} id */
  get(id) { return this.byId.get(id); }

  values() { return this.byId.values(); }

  /** Add a closure, or replace the one with its id.  @param {Closure} c */
  set(c) {
    const id = String(c.id);
    this.delete(id);
    this.byId.set(id, c);
    for (const n of c.nodes || []) add(this.byNode, String(n), id);
    for (const l of c.lanes || []) if (Array.isArray(l) && l.length === 2) add(this.byLane, laneKey(l[0], l[1]), id);
  }

  /** @param {string} id */
  delete(id) {
    const c = this.byId.get(id);
    if (!c) return;
    this.byId.delete(id);
    for (const n of c.nodes || []) remove(this.byNode, String(n), id);
    for (const l of c.lanes || []) if (Array.isArray(l) && l.length === 2) remove(this.byLane, laneKey(l[0], l[1]), id);
  }

  /** The closures of a node.  @param {unknown} node @returns {Closure[]} */
  atNode(node) { return this.#list(this.byNode.get(String(node))); }

  /** The closures of the lane between two nodes (either way).
   *  @param {unknown} a @param {unknown} b @returns {Closure[]} */
  atLane(a, b) { return this.#list(this.byLane.get(laneKey(a, b))); }

  /** @param {Set<string> | undefined} ids @returns {Closure[]} */
  #list(ids) { return [...(ids || [])].map((id) => /** @type {Closure} */ (this.byId.get(id))); }
}

/** @param {Map<string, Set<string>>} m @param {string} k @param {string} id */
function add(m, k, id) {
  let s = m.get(k);
  if (!s) { s = new Set(); m.set(k, s); }
  s.add(id);
}

/** @param {Map<string, Set<string>>} m @param {string} k @param {string} id */
function remove(m, k, id) {
  const s = m.get(k);
  if (s) { s.delete(id); if (!s.size) m.delete(k); }
}

/** What a closure closes, in words: "node 12", "lane 3–4", "nodes 5, 6 and lane 3–4".
 *  @param {{ nodes?: NodeId[], lanes?: NodeId[][] }} c */
export function closureWhat(c) {
  const nodes = c.nodes || []; const lanes = c.lanes || [];
  const parts = [];
  if (nodes.length) parts.push(`node${nodes.length > 1 ? 's' : ''} ${nodes.join(', ')}`);
  if (lanes.length) parts.push(`lane${lanes.length > 1 ? 's' : ''} ${lanes.map((l) => `${l[0]}–${l[1]}`).join(', ')}`);
  return parts.join(' and ') || 'nothing';
}

/**
 * What an operator typed to close something: a node ("12") or a lane ("3-4", "3–4",
 * "3 4", "3,4"); null when empty. `has` tells the map's node ids (which may contain a
 * dash themselves), `parse` turns a text into one.
 * @param {string} text @param {(t: string) => boolean} has @param {(t: string) => NodeId} parse
 * @returns {{ nodes: NodeId[], lanes: NodeId[][] } | null}
 */
export function parseTarget(text, has, parse) {
  const t = text.trim();
  if (!t) return null;
  if (has(t)) return { nodes: [parse(t)], lanes: [] };
  for (let i = 1; i < t.length - 1; i++) {
    if (!/[-–—,\s]/.test(t[i])) continue;
    const a = t.slice(0, i).trim(); const b = t.slice(i + 1).trim();
    if (a && b && has(a) && has(b)) return { nodes: [], lanes: [[parse(a), parse(b)]] };
  }
  const m = /^([^\s,–—]+?)\s*(?:[-–—,]|\s)\s*([^\s,–—]+)$/.exec(t);
  return m ? { nodes: [], lanes: [[parse(m[1]), parse(m[2])]] } : { nodes: [parse(t)], lanes: [] };
}

/**
 * The body of `POST v1/maps/{id}/closures` from the confirm form's fields: `from`/`to` are
 * the texts typed (empty: now / open-ended). An error message instead when one is no number
 * or the end is not after the start.
 * @param {{ nodes: NodeId[], lanes: NodeId[][] }} target
 * @param {{ reason: string, from: string, to: string, replan: boolean }} f
 * @returns {{ body: Record<string, any> } | { error: string }}
 */
export function closureBody(target, f) {
  /** @type {Record<string, any>} */
  const body = { nodes: target.nodes, lanes: target.lanes, end: null, reason: f.reason.trim(), replan: f.replan };
  const from = f.from.trim(); const to = f.to.trim();
  if (from) {
    const s = Number(from);
    if (!Number.isFinite(s)) return { error: 'the start must be a number of seconds (or empty: now)' };
    body.start = s;
  }
  if (to) {
    const e = Number(to);
    if (!Number.isFinite(e)) return { error: 'the end must be a number of seconds (or empty: open-ended)' };
    if (body.start !== undefined && e <= body.start) return { error: 'the end must be after the start' };
    body.end = e;
  }
  return { body };
}
