// @ts-check
/* view/map — the map itself: its static layer (cells, lanes, one-way arrows, nodes, the
 * no-parking nodes of a make-way map: a handful of <path>s built once per map), pan and zoom (the viewBox, in the store), sizes
 * in screen pixels, node ids (only those in view, only when big enough to read), and
 * clicks on nodes (select one, or fill the route form's start/goal) and on nodes and lanes
 * (close one in "Close…" mode; reopen a closed one in any mode). */

import { cellXY, nearestNode, nodeXY, pickAt } from '../geometry.js';
import { esc, r3 } from '../format.js';
import { makesWay } from '../movable.js';
import { notify, selectNode, setPick, setView, state } from '../store.js';
import { setMarkerScale } from './agvs.js';
import { hidePop, offer } from './closure-form.js';
import { $, input } from './dom.js';
import { scrollToNode } from './gantt.js';
import { fillPicked } from './route-form.js';

/** @typedef {import('../types.js').Geometry} Geometry */

/** @type {SVGSVGElement} */ let svg;
/** The map element's size in CSS pixels, kept by a ResizeObserver. */
const mapSize = { w: 0, h: 0 };

/** A message over the map ('' hides it): no maps, a map that cannot be drawn, an error.
 *  @param {string} msg */
export function showEmpty(msg) {
  const el = $('#map-empty');
  el.textContent = msg;
  el.hidden = !msg;
}

/** Build the static layer of the shown map (or empty it when there is none). */
export function drawStatic() {
  const g = state.geo;
  if (!g) { $('#layer-static').innerHTML = ''; return; }
  const U = g.U;
  const parts = [];
  if (g.grid) {
    const { rows, cols, spacing } = g.grid;
    parts.push(`<rect class="cells-free" x="${r3(-U / 2)}" y="${r3(-((rows - 1) * spacing) - U / 2)}" width="${r3(cols * spacing)}" height="${r3(rows * spacing)}"/>`);
    if (g.grid.blocked.length) {
      const d = [];
      for (const n of g.grid.blocked) {
        const [x, y] = cellXY(g.grid, n);
        d.push(`M${r3(x - U / 2)} ${r3(-y - U / 2)}h${r3(U)}v${r3(U)}h${r3(-U)}z`);
      }
      parts.push(`<path class="cells-blocked" d="${d.join('')}"/>`);
    }
  }
  const two = []; const one = []; const arrows = [];
  for (const l of g.lanes) {
    const x1 = g.xs[l.a]; const y1 = -g.ys[l.a]; const x2 = g.xs[l.b]; const y2 = -g.ys[l.b];
    const seg = `M${r3(x1)} ${r3(y1)}L${r3(x2)} ${r3(y2)}`;
    if (l.fwd && l.back) { two.push(seg); continue; }
    one.push(seg);
    // An arrow at the middle, pointing the way the lane may be driven.
    const [sx, sy, tx, ty] = l.fwd ? [x1, y1, x2, y2] : [x2, y2, x1, y1];
    const len = Math.hypot(tx - sx, ty - sy) || 1;
    const ux = (tx - sx) / len; const uy = (ty - sy) / len;
    const mx = (sx + tx) / 2; const my = (sy + ty) / 2;
    const a = U * 0.17;
    arrows.push(`M${r3(mx + ux * a)} ${r3(my + uy * a)}L${r3(mx - ux * a - uy * a * 0.8)} ${r3(my - uy * a + ux * a * 0.8)}L${r3(mx - ux * a + uy * a * 0.8)} ${r3(my - uy * a - ux * a * 0.8)}z`);
  }
  if (two.length) parts.push(`<path class="lanes" stroke-width="${r3(U * 0.07)}" d="${two.join('')}"/>`);
  if (one.length) parts.push(`<path class="lanes-oneway" stroke-width="${r3(U * 0.06)}" d="${one.join('')}"/>`);
  if (arrows.length) parts.push(`<path class="arrows" d="${arrows.join('')}"/>`);
  const r = U * 0.16;
  const dots = [];
  for (let i = 0; i < g.ids.length; i++) {
    const x = g.xs[i]; const y = -g.ys[i];
    dots.push(`M${r3(x - r)} ${r3(y)}a${r3(r)} ${r3(r)} 0 1 0 ${r3(2 * r)} 0a${r3(r)} ${r3(r)} 0 1 0 ${r3(-2 * r)} 0`);
  }
  parts.push(`<path class="nodes" stroke-width="${r3(U * 0.035)}" d="${dots.join('')}"/>`);
  // No make-way route may end at these (aisles, crossings kept free): a ring struck through.
  if (makesWay(state.map)) {
    const nr = U * 0.22; const k = nr * Math.SQRT1_2; const np = [];
    for (const n of (state.map && state.map.no_parking) || []) {
      const p = nodeXY(g, n);
      if (p) np.push(`M${r3(p[0] - nr)} ${r3(p[1])}a${r3(nr)} ${r3(nr)} 0 1 0 ${r3(2 * nr)} 0a${r3(nr)} ${r3(nr)} 0 1 0 ${r3(-2 * nr)} 0M${r3(p[0] - k)} ${r3(p[1] - k)}L${r3(p[0] + k)} ${r3(p[1] + k)}`);
    }
    if (np.length) parts.push(`<path class="no-parking" stroke-width="${r3(U * 0.035)}" d="${np.join('')}"/>`);
  }
  $('#layer-static').innerHTML = parts.join('');
  // The hatching of holds, scaled to the map.
  const hatch = $('#hatch');
  const hw = String(r3(U * 0.16));
  hatch.setAttribute('width', hw); hatch.setAttribute('height', hw);
  const rect = /** @type {Element} */ (hatch.querySelector('rect'));
  rect.setAttribute('width', hw); rect.setAttribute('height', hw);
  const ln = /** @type {Element} */ (hatch.querySelector('line'));
  ln.setAttribute('y2', hw); ln.setAttribute('stroke-width', String(r3(U * 0.07)));
}

// ---- pan and zoom -------------------------------------------------------------------------
/** Show the whole map. */
export function fitView() {
  if (!state.geo) return;
  setView({ ...state.geo.bbox });
  notify('view');
}

/** Screen pixels per map unit at the current zoom. */
export function pxPerUnit() {
  const v = state.view;
  if (!v || !mapSize.w) return 1;
  return Math.min(mapSize.w / v.w, mapSize.h / v.h);
}

/** Sizes in screen pixels: route strokes, and a floor for the markers when zoomed out. */
function updateScale() {
  if (!state.geo) return;
  const U = state.geo.U;
  const px = pxPerUnit() * U; // pixels per lane
  const routes = $('#layer-routes'); const holds = $('#layer-holds');
  routes.style.setProperty('--rw', `${Math.min(7, Math.max(1.6, px * 0.1)).toFixed(2)}px`);
  routes.style.setProperty('--rws', `${Math.min(10, Math.max(3.2, px * 0.16)).toFixed(2)}px`);
  routes.style.setProperty('--k', (Math.min(16, Math.max(7, px * 0.28)) / (px * 0.28)).toFixed(3));
  holds.style.setProperty('--k', (Math.min(40, Math.max(8, px * 0.72)) / (px * 0.72)).toFixed(3));
  // Idle AGVs' names: at most 12.5 px (moving ones scale with their marker).
  holds.style.setProperty('--fs', `${r3(Math.min(U * 0.26, 12.5 / pxPerUnit()))}px`);
  $('#layer-agvs').classList.toggle('tiny', px < 18);
  holds.classList.toggle('tiny', px < 18);
  setMarkerScale(Math.min(30, Math.max(10, px * 0.54)) / (px * 0.54));
  holds.style.setProperty('--idle-k', (Math.min(34, Math.max(8, px * 0.68)) / (px * 0.68)).toFixed(3));
}

/** Show state.view: the viewBox of both SVGs, then sizes and labels. */
export function applyView() {
  const v = state.view;
  if (!v) return;
  const vb = `${r3(v.x)} ${r3(v.y)} ${r3(v.w)} ${r3(v.h)}`;
  svg.setAttribute('viewBox', vb);
  $('#map-static').setAttribute('viewBox', vb);
  updateScale();
  scheduleLabels();
}

/** A screen point in map drawing units.  @param {number} clientX @param {number} clientY */
function toMap(clientX, clientY) {
  const m = svg.getScreenCTM();
  if (!m) return null;
  const p = new DOMPoint(clientX, clientY).matrixTransform(m.inverse());
  return { x: p.x, y: p.y };
}

/** Zoom by `factor` about a screen point (the middle without one), within limits.
 *  @param {number} factor @param {number} [cx] @param {number} [cy] */
function zoomAt(factor, cx, cy) {
  const v = state.view; const g = state.geo;
  if (!v || !g) return;
  const p = cx === undefined || cy === undefined ? { x: v.x + v.w / 2, y: v.y + v.h / 2 } : toMap(cx, cy);
  if (!p) return;
  const maxW = Math.max(g.bbox.w, g.bbox.h) * 3; const minW = g.U * 3;
  const w = Math.min(maxW, Math.max(minW, v.w / factor));
  const k = w / v.w;
  setView({ x: p.x - (p.x - v.x) * k, y: p.y - (p.y - v.y) * k, w, h: v.h * k });
  notify('view');
}

/** A click (not a drag) on the map: pick a node for the form; in "Close…" mode close the
 *  node or lane clicked; else select the node (and offer to reopen what is closed there).
 *  @param {PointerEvent} e */
function onMapClick(e) {
  const p = toMap(e.clientX, e.clientY);
  const g = state.geo;
  if (!p || !g) return;
  const i = nearestNode(g, p.x, p.y);
  if (state.pick) {
    if (i === null) return;
    fillPicked(state.pick, String(g.ids[i]));
    setPick(null);
    notify('pick');
    return;
  }
  const hit = pickAt(g, p.x, p.y);
  const target = !hit ? null : 'node' in hit ? { nodes: [g.ids[hit.node]], lanes: [] }
    : { nodes: [], lanes: [[g.ids[hit.lane.a], g.ids[hit.lane.b]]] };
  const at = { x: e.clientX, y: e.clientY };
  if (state.closing) { if (target) offer(target, at, true); return; }
  if (target) offer(target, at, false); else hidePop();
  const key = i === null ? null : String(g.ids[i]);
  selectNode(key);
  notify('node');
  if (key !== null) scrollToNode(key);
}

// ---- node ids -----------------------------------------------------------------------------
let labelsQueued = false;
/** Redraw the node ids on the next frame (once, however often asked). */
export function scheduleLabels() {
  if (labelsQueued) return;
  labelsQueued = true;
  requestAnimationFrame(() => { labelsQueued = false; drawLabels(); });
}

function drawLabels() {
  const layer = $('#layer-labels');
  const g = state.geo; const v = state.view;
  if (!g || !v || !input('#show-labels').checked) { layer.innerHTML = ''; return; }
  const ppu = pxPerUnit();
  const px = ppu * g.U;
  if (px < 16) { layer.innerHTML = ''; return; }
  const pad = g.U;
  const out = [];
  const fs = r3(Math.min(g.U * (px > 40 ? 0.2 : 0.24), 13 / ppu)); // at most 13 px
  const dy = r3(px > 40 ? -Math.min(g.U * 0.3, 17 / ppu) : 0);
  for (let i = 0; i < g.ids.length && out.length < 4000; i++) {
    const x = g.xs[i]; const y = -g.ys[i];
    if (x < v.x - pad || x > v.x + v.w + pad || y < v.y - pad || y > v.y + v.h + pad) continue;
    out.push(`<text class="node-label" x="${r3(x)}" y="${r3(y + dy)}">${esc(g.ids[i])}</text>`);
  }
  layer.setAttribute('font-size', String(fs));
  layer.innerHTML = out.join('');
}

// ---- wiring -------------------------------------------------------------------------------
/** Attach the map's handlers: wheel zoom, drag to pan, clicks, the toolbar. */
export function initMap() {
  svg = /** @type {SVGSVGElement} */ (/** @type {unknown} */ ($('#map')));
  new ResizeObserver(() => {
    const b = svg.getBoundingClientRect();
    mapSize.w = b.width; mapSize.h = b.height;
    updateScale();
    scheduleLabels();
  }).observe(svg);
  svg.addEventListener('wheel', (e) => {
    e.preventDefault();
    zoomAt(Math.exp(-e.deltaY * 0.0015), e.clientX, e.clientY);
  }, { passive: false });
  /** @type {{ x: number, y: number, view: import('../types.js').Box, moved: boolean, id: number } | null} */
  let drag = null;
  svg.addEventListener('pointerdown', (e) => {
    if (e.button !== 0 || !state.view) return;
    drag = { x: e.clientX, y: e.clientY, view: { ...state.view }, moved: false, id: e.pointerId };
  });
  svg.addEventListener('pointermove', (e) => {
    if (!drag || !state.view) return;
    const dx = e.clientX - drag.x; const dy = e.clientY - drag.y;
    if (!drag.moved && Math.hypot(dx, dy) < 4) return;
    if (!drag.moved) { drag.moved = true; svg.setPointerCapture(drag.id); svg.classList.add('dragging'); }
    const k = 1 / pxPerUnit();
    setView({ ...drag.view, x: drag.view.x - dx * k, y: drag.view.y - dy * k });
    notify('view');
  });
  svg.addEventListener('pointerup', (e) => {
    if (!drag) return;
    const wasDrag = drag.moved;
    drag = null;
    svg.classList.remove('dragging');
    if (!wasDrag) onMapClick(e);
  });
  svg.addEventListener('pointercancel', () => { drag = null; svg.classList.remove('dragging'); });
  $('#zoom-in').addEventListener('click', () => zoomAt(1.5));
  $('#zoom-out').addEventListener('click', () => zoomAt(1 / 1.5));
  $('#zoom-fit').addEventListener('click', fitView);
  $('#show-labels').addEventListener('change', scheduleLabels);
  $('#show-routes').addEventListener('change', () => notify('toggle'));
}

/** Show that a click on the map picks a node for the form.  @param {boolean} on */
export function showPicking(on) { svg.classList.toggle('picking', on); }
