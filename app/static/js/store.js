// @ts-check
/* store — the page's state and the only code that changes it. Other modules read `state`
 * and call the functions below; after a batch of changes they call `notify(reason)`, and
 * main.js (subscribed) redraws what that reason touches. No DOM: `node --test` imports it.
 *
 * Module-private things that are not the page's state stay in their modules: DOM element
 * caches of the views, a drag in progress, the EventSource of live.js. */

import { ClosureStore } from './closures.js';
import { byNatural } from './format.js';
import { buildGeometry } from './geometry.js';
import { WindowStore } from './windows.js';

/** @typedef {import('./types.js').Route} Route */
/** @typedef {import('./types.js').RouteCommitted} RouteCommitted */
/** @typedef {import('./types.js').Agv} Agv */
/** @typedef {import('./types.js').TimeWindow} TimeWindow */
/** @typedef {import('./types.js').Closure} Closure */
/** @typedef {import('./types.js').MapResource} MapResource */
/** @typedef {import('./types.js').Geometry} Geometry */
/** @typedef {import('./types.js').Index} Index */
/** @typedef {import('./types.js').Box} Box */

/** @typedef {import('./types.js').State} State the page's state (its fields: types.js) */

/** @type {State} */
const S = {
  maps: [],
  mapId: null,
  map: null,
  geo: null,
  routes: new Map(),
  movable: new Set(),
  windows: new WindowStore(),
  closures: new ClosureStore(),
  idx: null,
  time: 0,
  t0: 0,
  t1: 10,
  playing: false,
  speed: 1,
  selNode: null,
  selAgv: null,
  progressOpen: null,
  delayOpen: null,
  preview: null,
  pick: null,
  closing: false,
  lastEventId: null,
  loadSeq: 0,
  view: null,
  askedHeadings: new Map(),
};

/** The state, to read. (Changing it from outside this module is a bug: tsc says so.) */
export const state = /** @type {Readonly<State>} */ (S);

// ---- change notification -------------------------------------------------------------------
/** @typedef {(reason: string) => void} Listener */
/** @type {Set<Listener>} */
const listeners = new Set();

/** @param {Listener} fn @returns {() => void} unsubscribe */
export function subscribe(fn) {
  listeners.add(fn);
  return () => { listeners.delete(fn); };
}

/** Tell the subscribers that the state changed, and why: 'load', 'event', 'action',
 *  'select', 'preview', 'toggle' (redraw everything), 'map' (a new map), 'maps' (the list),
 *  'node' (node selection), 'time', 'playing', 'pick', 'closing' (the mode), 'view' (pan/zoom).
 *  @param {string} reason */
export function notify(reason) {
  for (const fn of listeners) fn(reason);
}

// ---- maps ----------------------------------------------------------------------------------
/** @param {MapResource[]} maps */
export function setMaps(maps) { S.maps = maps; }

/** Start showing another map (or none): forget everything of the last one.
 *  @param {string | null} id @returns {number} this load's sequence number */
export function beginMapLoad(id) {
  S.loadSeq += 1;
  S.mapId = id;
  S.routes = new Map(); S.movable = new Set(); S.windows.clear(); S.closures.clear(); S.idx = null;
  S.selNode = null; S.selAgv = null; S.preview = null; S.progressOpen = null; S.delayOpen = null;
  S.lastEventId = null;
  return S.loadSeq;
}

/** The map resource (with geometry) arrived.  @param {MapResource} m */
export function setMap(m) {
  S.map = m;
  S.geo = buildGeometry(m);
}

/** Replace routes, windows (and closures and AGVs, when given) with a snapshot of the
 *  service's.
 *  @param {Route[]} routes @param {TimeWindow[]} windows @param {Closure[]} [closures]
 *  @param {Agv[]} [agvs] */
export function setSnapshot(routes, windows, closures, agvs) {
  S.routes = new Map(routes.map((rt) => [rt.agv_id, rt]));
  S.windows.clear();
  for (const w of windows) S.windows.set(w.id, w);
  if (closures) { S.closures.clear(); for (const c of closures) S.closures.set(c); }
  if (agvs) S.movable = new Set(agvs.filter((a) => a.movable).map((a) => a.agv_id));
}

// ---- routes and windows --------------------------------------------------------------------
/** @param {Route} rt */
export function setRoute(rt) { S.routes.set(rt.agv_id, rt); }

/** A route request's answer: its route and the make-way routes committed with it, taken in
 *  as their `route.committed` events would be (each route without `made_way`, as GET
 *  …/routes/{agv} answers it). Returns the AGVs whose windows changed: the caller re-reads
 *  them (the idle window of an AGV that made way is gone).
 *  @param {RouteCommitted} answer @returns {string[]} */
export function setCommitted(answer) {
  const { made_way: made = [], ...rt } = answer;
  for (const m of made) setRoute(m);
  setRoute(rt);
  return [rt.agv_id, ...made.map((m) => m.agv_id).filter((a) => a !== rt.agv_id)];
}

/** An AGV resource (an answer of PATCH or PUT …/agvs, an `agv.idle` event): what the page
 *  keeps of it, its `movable`.  @param {Agv} agv */
export function setAgv(agv) {
  if (agv.movable) S.movable.add(agv.agv_id); else S.movable.delete(agv.agv_id);
}

/** The route is gone (released, or the AGV is idle now); its windows stay until re-read.
 *  @param {string} agv */
export function dropRoute(agv) { S.routes.delete(agv); }

/** The AGV is gone with its route and every window it held.  @param {string} agv */
export function dropAgv(agv) {
  S.routes.delete(agv);
  S.movable.delete(agv);
  S.windows.deleteAgv(agv);
}

/** What the service holds for an AGV now, instead of what the page knew.
 *  @param {string} agv @param {TimeWindow[]} windows */
export function replaceWindowsOf(agv, windows) {
  S.windows.deleteAgv(agv);
  for (const w of windows) S.windows.set(w.id, w);
}

/** @param {TimeWindow} w */
export function setWindow(w) { S.windows.set(w.id, w); }

/** @param {string} id */
export function dropWindow(id) { S.windows.delete(id); }

/** A closure added or changed.  @param {Closure} c */
export function setClosure(c) { S.closures.set(c); }

/** A closure reopened: it goes with the windows it held.  @param {string} id */
export function dropClosure(id) { S.closures.delete(id); S.windows.deleteAgv(id); }

/** A dry-run route to draw (null: none).  @param {Route | null} rt */
export function setPreview(rt) { S.preview = rt; }

/** Remember the heading asked for a route that is about to be committed.
 *  @param {string} agv @param {number} startTime @param {string | number} heading */
export function rememberAskedHeading(agv, startTime, heading) {
  S.askedHeadings.set(`${agv}|${startTime}`, heading);
}

/** The heading this page asked the route to start with, if it asked.  @param {Route} rt */
export function askedHeading(rt) { return S.askedHeadings.get(`${rt.agv_id}|${rt.start_time}`); }

// ---- live events ---------------------------------------------------------------------------
/**
 * Apply one event of the map's stream (api-contract.md, Events). Returns what the page must
 * re-read from the service: the windows of some AGVs (events about routes carry the route,
 * not its windows), or everything (a reset, an event it cannot apply, a kind it does not know).
 * @param {string} type @param {any} data
 * @returns {{ agvs: string[], full: boolean }}
 */
export function applyEvent(type, data) {
  const agv = data && typeof data === 'object' ? data.agv_id : undefined;
  const windowsOf = agv !== undefined ? [agv] : [];
  const hasId = data && typeof data === 'object' && data.id !== undefined;
  switch (type) {
    case 'route.committed':
    case 'route.retimed':
    case 'route.blocked':
      if (data && data.steps) setRoute(data);
      return { agvs: windowsOf, full: false };
    case 'route.released':
      if (agv !== undefined) dropRoute(agv);
      return { agvs: windowsOf, full: false };
    case 'agv.idle': // the AGV resource: idle now, and whether it is movable
      if (agv !== undefined) dropRoute(agv);
      if (agv !== undefined && typeof data.movable === 'boolean') setAgv(data);
      return { agvs: windowsOf, full: false };
    case 'agv.removed':
      if (agv !== undefined) dropAgv(agv);
      return { agvs: [], full: false };
    case 'progress':
      return { agvs: windowsOf, full: false };
    case 'route.advanced': {
      const rt = S.routes.get(agv);
      // A new object, so that the keyed route layer sees the change.
      if (rt && data) S.routes.set(agv, { ...rt, released_until: data.released_until, waiting_for: data.waiting_for || [] });
      return { agvs: [], full: false };
    }
    case 'hold.active':
      if (!hasId) return { agvs: [], full: true };
      setWindow({ ...data, state: 'active', waiting_for: [] });
      return { agvs: [], full: false };
    case 'hold.added':
      if (!hasId) return { agvs: [], full: true };
      setWindow(data);
      return { agvs: [], full: false };
    case 'hold.removed':
      if (!hasId) return { agvs: [], full: true };
      dropWindow(data.id);
      return { agvs: [], full: false };
    case 'closure.added': // the closure, not its windows (held under its id): re-read those
    case 'closure.active':
      if (!hasId) return { agvs: [], full: true };
      setClosure(type === 'closure.active' ? { ...data, state: 'active' } : data);
      return { agvs: [String(data.id)], full: false };
    case 'closure.removed':
      if (!hasId) return { agvs: [], full: true };
      dropClosure(String(data.id));
      return { agvs: [], full: false };
    default: // reset, or a kind of event this page does not know
      return { agvs: [], full: true };
  }
}

/** @param {number | null} id */
export function setLastEventId(id) { S.lastEventId = id; }

// ---- selection, time, view -----------------------------------------------------------------
/** @param {string | null} key */
export function selectNode(key) { S.selNode = key; }

/** Highlight an AGV, or stop highlighting it when it already is.  @param {string} agv */
export function toggleSelectedAgv(agv) { S.selAgv = S.selAgv === agv ? null : agv; }

/** @param {string | null} agv */
export function selectAgv(agv) { S.selAgv = agv; }

/** Open an AGV row's progress controls, or close them.  @param {string | null} agv */
export function toggleProgress(agv) { S.progressOpen = agv === null || S.progressOpen === agv ? null : agv; }

/** Open an AGV row's delay controls, or close them.  @param {string | null} agv */
export function toggleDelay(agv) { S.delayOpen = agv === null || S.delayOpen === agv ? null : agv; }

/** The time shown, kept inside the span.  @param {number} t */
export function setTime(t) { S.time = Math.min(S.t1, Math.max(S.t0, t)); }

/** @param {boolean} on */
export function setPlaying(on) { S.playing = on; }

/** @param {number} speed */
export function setSpeed(speed) { S.speed = speed > 0 ? speed : 1; }

/** @param {'start' | 'goal' | null} which */
export function setPick(which) { S.pick = which; }

/** "Close" mode on or off.  @param {boolean} on */
export function setClosing(on) { S.closing = on; }

/** @param {Box | null} box */
export function setView(box) { S.view = box; }

// ---- derived indexes -----------------------------------------------------------------------
/** The Gantt rows, kept while no node gained or lost its windows and the selection stands. */
let rowsCache = { rows: /** @type {string[]} */ ([]), sel: /** @type {string | null | undefined} */ (undefined) };

/**
 * Derive what the views read on a redraw (`state.idx`): idle AGVs, holds, holds per holder,
 * the Gantt rows (nodes with windows and the selected one, in map order), the AGVs listed;
 * and the slider's span, [t0, t1], from every window bound and route time with a margin.
 */
export function reindex() {
  const store = S.windows;
  /** @type {Map<string, TimeWindow>} */ const idle = new Map();
  /** @type {TimeWindow[]} */ const holds = [];
  /** @type {Map<string, number>} */ const holdsBy = new Map();
  let t0 = Infinity; let t1 = -Infinity;
  /** @param {number | null | undefined} t */
  const see = (t) => { if (t !== null && t !== undefined && Number.isFinite(t)) { if (t < t0) t0 = t; if (t > t1) t1 = t; } };
  for (const w of store.values()) {
    see(w.start); see(w.end);
    if (w.kind === 'idle') idle.set(w.agv_id, w);
    else if (w.kind === 'hold') { holds.push(w); holdsBy.set(w.agv_id, (holdsBy.get(w.agv_id) || 0) + 1); }
  }
  for (const rt of S.routes.values()) { see(rt.start_time); see(rt.arrival_time); }
  if (S.preview) { see(S.preview.start_time); see(S.preview.arrival_time); }
  if (t0 === Infinity) { t0 = 0; t1 = 10; }
  if (t1 - t0 < 1) t1 = t0 + 1;
  const span = t1 - t0;
  S.t0 = t0 - span * 0.02;
  S.t1 = t1 + span * 0.06;
  S.time = Math.min(S.t1, Math.max(S.t0, S.time));
  if (store.nodesChanged || rowsCache.sel !== S.selNode) {
    const g = S.geo;
    const order = (/** @type {string} */ k) => { const i = g ? g.byKey.get(k) : undefined; return i === undefined ? Infinity : i; };
    const rows = [...store.byNode.keys()];
    if (S.selNode !== null && !store.byNode.has(S.selNode)) rows.push(S.selNode);
    rows.sort((a, b) => order(a) - order(b) || byNatural(a, b));
    rowsCache = { rows, sel: S.selNode };
    store.nodesChanged = false;
  }
  const agvs = [...new Set([...S.routes.keys(), ...idle.keys()])].sort(byNatural);
  S.idx = { idle, holds, holdsBy, rows: rowsCache.rows, agvs };
  return S.idx;
}
