// @ts-check
/* actions — the controller: every user action that changes something at the service. Each
 * sends its request (api.js), takes the answer into the store, re-reads what the answer
 * does not carry (sync.js), reports the outcome (report.js: main.js shows it as a toast)
 * and notifies the store's subscribers, in that order — as the views did when they called
 * the API themselves. The views read their form or row, call one of these, and show what
 * it returns; they never import api.js or sync.js. No DOM: `node --test` imports this
 * module with a fake fetch (tests/web/js/actions.test.mjs).
 *
 * Most actions resolve to whether the service accepted (a view keeps its form open or
 * re-enables its button when not); planRoute resolves to the answer, which the route form
 * shows field by field. */

import { api, enc, mapPath } from './api.js';
import { closureWhat } from './closures.js';
import { fmtT, madeWayText, waitText } from './format.js';
import { parseNode } from './geometry.js';
import { movableRequest } from './movable.js';
import { report, reportRefusal } from './report.js';
import {
  dropAgv, dropClosure, dropWindow, notify, rememberAskedHeading, selectAgv, setAgv, setClosure,
  setCommitted, setPreview, setRoute, setTime, setWindow, state, toggleDelay, toggleProgress,
} from './store.js';
import { refreshAgvs, refreshRoutes } from './sync.js';

/** @typedef {import('./types.js').ApiResult} ApiResult */
/** @typedef {import('./types.js').Closure} Closure */
/** @typedef {import('./types.js').RouteCommitted} RouteCommitted */

// ---- routes --------------------------------------------------------------------------------
/**
 * Request a route, or a dry run of one (`body.dry_run`): the route form builds the body.
 * A dry run becomes the preview; a committed route joins the map with the make-way routes
 * of the AGVs it moved, and the slider jumps to its start unless it is within its span.
 * @param {Record<string, any>} body @returns {Promise<ApiResult>} the service's answer
 */
export async function planRoute(body) {
  const r = await api('POST', mapPath('/routes'), body);
  if (!r.ok) return r; // the form shows the problem, field by field: no toast
  /** @type {RouteCommitted} */
  const rt = r.data;
  const made = rt.made_way || [];
  const moved = madeWayText(made, { dry: body.dry_run });
  if (body.dry_run) {
    setPreview(rt);
    notify('preview');
    if (moved) report(`Dry run for ${rt.agv_id} — ${moved}`);
    return r;
  }
  setPreview(null);
  // Older route resources do not carry the heading asked for: the page remembers it.
  if (body.start_heading !== undefined) rememberAskedHeading(rt.agv_id, rt.start_time, body.start_heading);
  const changed = setCommitted(rt);
  selectAgv(null);
  const first = state.routes.size === 1 + made.length;
  await refreshAgvs(changed);
  notify('action');
  if (moved) report(`Route committed for ${rt.agv_id} — ${moved}`);
  // Show it moving: jump to its start unless the slider is within its span already.
  if (first || state.time < rt.start_time || state.time > rt.arrival_time) { setTime(rt.start_time); notify('time'); }
  return r;
}

/** Cancel an AGV's route and release its windows.  @param {string} agv @returns {Promise<boolean>} */
export async function releaseRoute(agv) {
  const r = await api('DELETE', mapPath(`/routes/${enc(agv)}`));
  if (!r.ok) { reportRefusal(`Release ${agv}`, r); return false; }
  dropAgv(agv);
  if (state.selAgv === agv) selectAgv(null);
  report(`Released the route of ${agv}`);
  notify('action');
  return true;
}

/** Remove an idle AGV and what it holds.  @param {string} agv @returns {Promise<boolean>} */
export async function removeAgv(agv) {
  const r = await api('DELETE', mapPath(`/agvs/${enc(agv)}`));
  if (!r.ok) { reportRefusal(`Remove ${agv}`, r); return false; }
  dropAgv(agv);
  report(`Removed ${agv}`);
  notify('action');
  return true;
}

// ---- reports from the floor ----------------------------------------------------------------
/**
 * Report an AGV's progress: it reached step `step` of its route, or (null) it is where its
 * route has it at the slider's time. Confirmed maps need the time of a node report: the
 * slider's. Closes the row's progress controls.
 * @param {string} agv @param {number | null} step @returns {Promise<boolean>}
 */
export async function reportProgress(agv, step) {
  const rt = state.routes.get(agv);
  if (!rt) return false;
  /** @type {{ node?: unknown, step?: number, time?: number }} */
  let body;
  if (step !== null) {
    const confirmed = state.map && state.map.execution === 'confirmed';
    const node = rt.steps[step].node;
    body = confirmed ? { node, step, time: state.time } : { node, step };
  } else body = { time: state.time };
  const r = await api('POST', mapPath(`/agvs/${enc(agv)}/progress`), body);
  if (!r.ok) { reportRefusal(`Progress of ${agv}`, r); return false; }
  const n = r.data && typeof r.data.released === 'number' ? r.data.released : null;
  report(`${agv} reached ${body.node !== undefined ? `node ${body.node}` : fmtT(body.time)}${n !== null ? `: ${n} window${n === 1 ? '' : 's'} released` : ''}`);
  toggleProgress(null);
  await refreshAgvs([agv]);
  notify('action');
  return true;
}

/**
 * Report a delay: the AGV stands at its last reported node and cannot leave before `until`;
 * null is a breakdown (it holds its node with no end); "repaired" is a delay until now. The
 * routes re-timed behind it are re-read (its own comes with the answer). Closes the row's
 * delay controls.
 * @param {string} agv @param {number | null} until @returns {Promise<boolean>}
 */
export async function reportDelay(agv, until) {
  const r = await api('POST', mapPath(`/agvs/${enc(agv)}/delay`), { until });
  if (!r.ok) { reportRefusal(`Delay of ${agv}`, r); return false; }
  if (r.data && r.data.route) setRoute(r.data.route);
  const others = ((r.data && r.data.retimed) || []).filter((/** @type {string} */ a) => a !== agv);
  report(until === null ? `${agv} broke down at node ${r.data.node}` : `${agv} cannot leave node ${r.data.node} before ${fmtT(until)}${others.length ? `: re-timed ${others.join(', ')}` : ''}`);
  toggleDelay(null);
  await refreshRoutes(others);
  await refreshAgvs([agv, ...others]);
  notify('action');
  return true;
}

/** Flip whether the service may move an idle AGV out of another's way (its `movable`).
 *  @param {string} agv @returns {Promise<boolean>} */
export async function toggleMovable(agv) {
  const req = movableRequest(agv, !state.movable.has(agv));
  const r = await api(req.method, mapPath(req.path), req.body);
  if (!r.ok) { reportRefusal(`Movable ${agv}`, r); return false; }
  setAgv(r.data);
  report(r.data.movable ? `${agv} is movable: the service may move it out of the way` : `${agv} is not movable: it keeps its node`);
  notify('action');
  return true;
}

// ---- holds ---------------------------------------------------------------------------------
/**
 * Hold a node for someone (a forklift, a person) from `start` to `end` (null: no end).
 * @param {string} nodeKey the node (its key, as the node panel has it) @param {string} holder
 * @param {number} start @param {number | null} end @returns {Promise<boolean>}
 */
export async function addHold(nodeKey, holder, start, end) {
  const r = await api('POST', mapPath('/reservations'), { agv_id: holder, node: parseNode(state.geo, nodeKey), start, end });
  if (!r.ok) { reportRefusal('Hold', r); return false; }
  if (r.data && r.data.id) setWindow(r.data);
  report(`${holder} holds node ${nodeKey} from ${fmtT(start)} to ${fmtT(end)}`);
  notify('action');
  return true;
}

/** @param {string} id the hold's reservation id @returns {Promise<boolean>} */
export async function removeHold(id) {
  const r = await api('DELETE', mapPath(`/reservations/${enc(id)}`));
  if (!r.ok) { reportRefusal('Remove hold', r); return false; }
  dropWindow(id);
  notify('action');
  return true;
}

// ---- closures ------------------------------------------------------------------------------
/**
 * Close nodes or lanes: `body` as closures.js's closureBody builds it from the form. The
 * closure's windows are held under its id, and the routes it met may have changed: both
 * are re-read.
 * @param {Record<string, any>} body @returns {Promise<boolean>}
 */
export async function addClosure(body) {
  const what = closureWhat(body);
  const r = await api('POST', mapPath('/closures'), body);
  if (!r.ok) { reportRefusal(`Close ${what}`, r); return false; }
  /** @type {Closure} */ const c = r.data;
  if (c && c.id !== undefined) {
    setClosure(c);
    const affected = c.affected || [];
    await Promise.all([refreshAgvs([String(c.id), ...affected]), refreshRoutes(affected)]);
  }
  const waits = c && (c.waiting_for || []).length ? `, pending: waits for ${(c.waiting_for || []).map(waitText).join(', ')} to leave` : '';
  report(`Closed ${what}${c && c.id !== undefined ? ` (${c.id}${waits})` : ''}`);
  notify('action');
  return true;
}

/** Reopen a closure: gone from the map with its windows. One already gone (404) is gone
 *  here too.  @param {string} id @returns {Promise<boolean>} */
export async function reopenClosure(id) {
  const c = state.closures.get(id);
  const r = await api('DELETE', mapPath(`/closures/${enc(id)}`));
  if (!r.ok && r.status !== 404) { reportRefusal(`Reopen ${id}`, r); return false; }
  dropClosure(id);
  report(`Reopened ${c ? closureWhat(c) : id} (${id})`);
  notify('action');
  return true;
}
