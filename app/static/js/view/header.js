// @ts-check
/* view/header — the top bar: the map picker, the shown map's size and vehicle profile, and
 * the live-updates indicator. */

import { esc } from '../format.js';
import { state } from '../store.js';
import { $, input } from './dom.js';

/** The picker's options, from state.maps, with the shown map chosen. */
export function renderMapList() {
  const sel = input('#map-select');
  sel.innerHTML = state.maps.length ? state.maps.map((m) => {
    const size = m.kind === 'grid' && m.rows ? `grid ${m.cols} × ${m.rows}` : `graph, ${m.node_count} nodes`;
    return `<option value="${esc(m.id)}">${esc(m.id)} · ${esc(size)}</option>`;
  }).join('') : '<option value="">no maps</option>';
  showMapId();
}

/** Choose the shown map in the picker (when it is one of its options). */
export function showMapId() {
  const sel = input('#map-select');
  if (state.mapId && state.maps.some((m) => m.id === state.mapId)) sel.value = state.mapId;
}

/** The shown map's size and vehicle profile. */
export function renderMeta() {
  const m = state.map;
  if (!m) return;
  const v = m.vehicle || { speed: 1 };
  const size = m.kind === 'grid' ? `grid ${m.cols} × ${m.rows}` : 'graph';
  const veh = [`v ${v.speed} m/s`, v.acceleration != null ? `a ${v.acceleration}` : 'a ∞',
    v.deceleration != null ? `d ${v.deceleration}` : 'd ∞', `rot ${v.rotation_time} s/90°`,
    `clearance ${v.clearance} s`].join(' · ');
  $('#map-meta').innerHTML = `<b>${esc(size)}</b> · ${esc(m.node_count)} nodes · ${esc(m.arc_count)} arcs · <span title="vehicle profile">${esc(veh)}</span>`;
}

/** The live indicator: 'on', 'wait' (connecting) or 'off', with words.
 *  @param {'on' | 'wait' | 'off'} mode @param {string} text */
export function setLive(mode, text) {
  $('#live').className = `live live--${mode}`;
  $('#live-text').textContent = text;
}
