// @ts-check
/* view/agvs — the AGV markers on the map: one group per route, rebuilt when its route
 * changes, moved (motion.js) on every tick of the time slider without a redraw. */

import { agvColour, esc, r3 } from '../format.js';
import { agvAt } from '../motion.js';
import { askedHeading, state } from '../store.js';
import { $, syncKeyed } from './dom.js';

/** @typedef {import('../types.js').Route} Route */
/** @typedef {import('../motion.js').MotionContext} MotionContext */
/** @typedef {{ item: Route, el: SVGGElement, rot: Element, cls: string }} Marker */

/** @type {Map<string, Marker>} agv → its marker */
const agvEls = new Map();
/** The markers' scale: above 1 when zoomed out so far that they would be too small to see. */
let markerK = 1;
/** The selected AGV when the markers were last placed (the others are dimmed). */
let lastPlacedSel = /** @type {string | null} */ (null);

/** What motion.js needs for a route of the shown map.  @param {Route} rt @returns {MotionContext | null} */
export function motionContext(rt) {
  if (!state.geo || !state.map) return null;
  return { geo: state.geo, vehicle: state.map.vehicle || { speed: 1 }, askedHeading: askedHeading(rt) };
}

/** Rebuild the markers whose route changed, then place them. */
export function drawAgvs() {
  const g = state.geo; const layer = $('#layer-agvs');
  if (!g) { layer.textContent = ''; agvEls.clear(); return; }
  const U = g.U;
  /** @type {Marker[]} */
  const changed = [];
  syncKeyed(layer, agvEls, state.routes, (c) => {
    const col = agvColour(c.item.agv_id);
    c.el.dataset.agv = c.item.agv_id;
    c.el.innerHTML = `<circle class="agv-ring" r="${r3(U * 0.4)}" stroke-width="${r3(U * 0.06)}" stroke-dasharray="${r3(U * 0.12)} ${r3(U * 0.08)}"/>`
      + `<g class="agv-rot"><rect class="agv-body" x="${r3(-U * 0.27)}" y="${r3(-U * 0.2)}" width="${r3(U * 0.54)}" height="${r3(U * 0.4)}" rx="${r3(U * 0.07)}" fill="${col}" stroke-width="${r3(U * 0.035)}"/>`
      + `<path class="agv-nose" d="M${r3(U * 0.08)} ${r3(-U * 0.12)}L${r3(U * 0.25)} 0L${r3(U * 0.08)} ${r3(U * 0.12)}z"/></g>`
      + `<text class="agv-label" y="${r3(-U * 0.45)}" font-size="${r3(U * 0.26)}" stroke-width="${r3(U * 0.06)}">${esc(c.item.agv_id)}</text>`;
    c.rot = /** @type {Element} */ (c.el.querySelector('.agv-rot'));
    c.cls = '';
    changed.push(c);
  });
  // A new selection dims other markers: place all of them then.
  placeAgvs(state.selAgv !== lastPlacedSel ? null : changed);
}

/** Move the markers to state.time (all of them, or just `only`).  @param {Marker[] | null} [only] */
export function placeAgvs(only = null) {
  lastPlacedSel = state.selAgv;
  for (const a of only || agvEls.values()) {
    const ctx = motionContext(a.item);
    const at = ctx && agvAt(a.item, state.time, ctx);
    if (!at) { a.el.setAttribute('display', 'none'); continue; }
    a.el.setAttribute('transform', `translate(${r3(at.x)} ${r3(at.y)})${markerK !== 1 ? ` scale(${r3(markerK)})` : ''}`);
    a.rot.setAttribute('transform', `rotate(${r3(-at.h)})`);
    const cls = `agv agv--${at.state}${state.selAgv && state.selAgv !== a.item.agv_id ? ' dim' : ''}`;
    if (cls !== a.cls) { a.el.setAttribute('class', cls); a.cls = cls; }
  }
}

/** The markers' scale changed with the zoom: place them again when it did.  @param {number} k */
export function setMarkerScale(k) {
  if (Math.abs(k - markerK) > 1e-3) { markerK = k; placeAgvs(); }
}
