// @ts-check
/* windows — the reserved time windows the page knows, indexed by id, by node and by holder
 * (an AGV or a hold's holder). Only store.js changes the instance it owns; views read it. */

/** @typedef {import('./types.js').TimeWindow} TimeWindow */

/** @param {TimeWindow} w */
const startOf = (w) => (w.start === null || w.start === undefined ? -Infinity : w.start);

export class WindowStore {
  constructor() {
    /** @type {Map<string, TimeWindow>} */ this.byId = new Map();
    /** @type {Map<string, TimeWindow[]>} node key → its windows */ this.byNode = new Map();
    /** @type {Map<string, Set<string>>} holder → window ids */ this.byAgv = new Map();
    /** @type {Set<string>} node keys whose lists need sorting */ this.unsorted = new Set();
    /** True when a node gained its first window or lost its last: the Gantt rows change. */
    this.nodesChanged = true;
  }

  clear() {
    this.byId.clear(); this.byNode.clear(); this.byAgv.clear(); this.unsorted.clear();
    this.nodesChanged = true;
  }

  get size() { return this.byId.size; }

  /** @param {string} id */
  get(id) { return this.byId.get(id); }

  values() { return this.byId.values(); }

  /** Add a window, or replace the one with that id.  @param {string} id @param {TimeWindow} w */
  set(id, w) {
    if (this.byId.has(id)) this.delete(id);
    this.byId.set(id, w);
    const k = String(w.node);
    let list = this.byNode.get(k);
    if (!list) { list = []; this.byNode.set(k, list); this.nodesChanged = true; }
    list.push(w);
    this.unsorted.add(k);
    let mine = this.byAgv.get(w.agv_id);
    if (!mine) { mine = new Set(); this.byAgv.set(w.agv_id, mine); }
    mine.add(id);
  }

  /** @param {string} id */
  delete(id) {
    const w = this.byId.get(id);
    if (!w) return;
    this.byId.delete(id);
    const k = String(w.node);
    const list = this.byNode.get(k);
    if (list) {
      const i = list.indexOf(w);
      if (i >= 0) list.splice(i, 1);
      if (!list.length) { this.byNode.delete(k); this.nodesChanged = true; }
    }
    const mine = this.byAgv.get(w.agv_id);
    if (mine) { mine.delete(id); if (!mine.size) this.byAgv.delete(w.agv_id); }
  }

  /** Every window of a holder.  @param {string} agv */
  deleteAgv(agv) {
    const mine = this.byAgv.get(agv);
    if (mine) for (const id of [...mine]) this.delete(id);
  }

  /** @param {string} agv @returns {TimeWindow[]} */
  ofAgv(agv) {
    return [...(this.byAgv.get(agv) || [])].map((id) => /** @type {TimeWindow} */ (this.byId.get(id)));
  }

  /** The windows of a node, by start (sorted lazily, on the first read after a change).
   *  @param {string} k a node key, String(id) @returns {TimeWindow[]} */
  atNode(k) {
    const list = this.byNode.get(k);
    if (!list) return [];
    if (this.unsorted.has(k)) { list.sort((a, b) => startOf(a) - startOf(b)); this.unsorted.delete(k); }
    return list;
  }
}
