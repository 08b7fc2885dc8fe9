// @ts-check
/* view/header — the top bar: the map picker, the shown map's size, vehicle profile and
 * whether its idle AGVs make way, and the live-updates indicator. */

import { esc } from '../format.js';
import { makesWay } from '../movable.js';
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

/** The shown map's size and vehicle profile; "idle AGVs make way" on maps where they do
 *  (`hold`, the default, goes unsaid). */
export function renderMeta() {
  const m = state.map;
  if (!m) return;
  const v = m.vehicle || { speed: 1 };
  const size = m.kind === 'grid' ? `grid ${m.cols} × ${m.rows}` : 'graph';
  const veh = [`v ${v.speed} m/s`, v.acceleration != null ? `a ${v.acceleration}` : 'a ∞',
    v.deceleration != null ? `d ${v.deceleration}` : 'd ∞', `rot ${v.rotation_time} s/90°`,
    `clearance ${v.clearance} s`].join(' · ');
  let way = '';
  if (makesWay(m)) {
    const np = m.no_parking || [];
    const title = `idle_agvs: make_way — movable idle AGVs in a request's way are moved to a free node nearby, at most ${m.make_way_depth ?? 3} per request`
      + `${np.length ? `; no parking at node${np.length === 1 ? '' : 's'} ${np.slice(0, 20).join(', ')}${np.length > 20 ? ', …' : ''}` : ''}`;
    way = ` · <span class="meta-makeway" title="${esc(title)}">idle AGVs make way</span>`;
  }
  $('#map-meta').innerHTML = `<b>${esc(size)}</b> · ${esc(m.node_count)} nodes · ${esc(m.arc_count)} arcs · <span title="vehicle profile">${esc(veh)}</span>${way}`;
}

/** The live indicator: 'on', 'wait' (connecting) or 'off', with words.
 *  @param {'on' | 'wait' | 'off'} mode @param {string} text */
export function setLive(mode, text) {
  $('#live').className = `live live--${mode}`;
  $('#live-text').textContent = text;
}
