// @ts-check
/* sync — read the shown map's routes, windows, closures and AGVs from the service into the
 * store: all of them (a snapshot), or those of some AGVs after a change. The callers notify;
 * a snapshot that cannot be read is reported (report.js), not shown: no view here. */

import { api, enc, mapPath } from './api.js';
import { reportRefusal } from './report.js';
import { replaceWindowsOf, setRoute, setSnapshot, state } from './store.js';

/** Replace routes, windows, closures and what the page keeps of the AGVs (their `movable`)
 *  with the service's. False when they could not be read, or another map was chosen
 *  meanwhile (`seq` is the load it belongs to).
 *  @param {number} [seq] @returns {Promise<boolean>} */
export async function loadState(seq = state.loadSeq) {
  const [routes, res, cls, agvs] = await Promise.all([api('GET', mapPath('/routes')), api('GET', mapPath('/reservations')),
    api('GET', mapPath('/closures')), api('GET', mapPath('/agvs'))]);
  if (seq !== state.loadSeq) return false;
  const failed = [routes, res, cls, agvs].find((r) => !r.ok);
  if (failed) {
    reportRefusal('Could not load the map state', failed);
    return false;
  }
  setSnapshot((routes.data && routes.data.items) || [], (res.data && res.data.items) || [],
    (cls.data && cls.data.items) || [], (agvs.data && agvs.data.items) || []);
  return true;
}

/** Re-read some AGVs' routes (after a delay: their release and waits changed too).
 *  @param {string[]} agvs */
export async function refreshRoutes(agvs) {
  const answers = await Promise.all(agvs.map((a) => api('GET', mapPath(`/routes/${enc(a)}`))));
  answers.forEach((r) => { if (r.ok && r.data) setRoute(r.data); });
}

/** Replace what the page knows of some AGVs' windows with the service's.
 *  @param {string[]} agvs */
export async function refreshAgvs(agvs) {
  const answers = await Promise.all(agvs.map((a) => api('GET', mapPath(`/reservations?agv_id=${enc(a)}`))));
  answers.forEach((r, i) => { if (r.ok) replaceWindowsOf(agvs[i], (r.data && r.data.items) || []); });
}
