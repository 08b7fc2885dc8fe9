// @ts-check
/* view/layers — what is drawn over the map on every change: closures, holds and idle AGVs, the routes
 * (the released part solid, the rest dashed, who waits for whom, where a route is blocked;
 * a make-way route dotted),
 * the dry-run preview and the selected node's ring. Routes are keyed by AGV: a redraw
 * rebuilds only the ones whose route changed. */

import { closureWhat } from '../closures.js';
import { agvColour, agvSlot, esc, fmtSpan, fmtStart, fmtT, r3, reasonText, waitText } from '../format.js';
import { nodeXY } from '../geometry.js';
import { isNow } from '../motion.js';
import { state } from '../store.js';
import { $, input, syncKeyed } from './dom.js';

/** @typedef {import('../types.js').Route} Route */

/** Holds (a square, hatched; "pending" while it waits) and idle AGVs (a square with its name). */
export function drawHolds() {
  const g = state.geo; const idx = state.idx; const layer = $('#layer-holds');
  if (!g || !idx) { layer.innerHTML = ''; return; }
  const U = g.U; const out = [];
  for (const w of idx.holds) {
    const p = nodeXY(g, w.node);
    if (!p) continue;
    const s = U * 0.36;
    const now = isNow(w, state.time) ? ' now' : '';
    const pend = w.state === 'pending' ? ' pending' : '';
    const waits = pend && (w.waiting_for || []).length ? `; pending, waits for ${(w.waiting_for || []).map(waitText).join(', ')}` : '';
    out.push(`<rect class="hold-mark${now}${pend}" data-hold="${esc(w.id)}" x="${r3(p[0] - s)}" y="${r3(p[1] - s)}" width="${r3(2 * s)}" height="${r3(2 * s)}" rx="${r3(U * 0.06)}" stroke-width="${r3(U * 0.05)}"><title>hold by ${esc(w.agv_id)} at node ${esc(w.node)}: ${esc(fmtSpan(w.start, w.end))}${esc(waits)}</title></rect>`);
  }
  for (const w of idx.idle.values()) {
    const p = nodeXY(g, w.node);
    if (!p) continue;
    const s = U * 0.34; const col = agvColour(w.agv_id);
    out.push(`<g class="idle" data-agv="${esc(w.agv_id)}"><rect class="idle-mark" x="${r3(p[0] - s)}" y="${r3(p[1] - s)}" width="${r3(2 * s)}" height="${r3(2 * s)}" rx="${r3(U * 0.08)}" stroke="${col}" stroke-width="${r3(U * 0.07)}"/>`
      + `<text class="idle-text" x="${r3(p[0])}" y="${r3(p[1])}" font-size="${r3(U * 0.2)}" fill="${col}">idle</text>`
      + `<text class="agv-label" x="${r3(p[0])}" y="${r3(p[1] - U * 0.5)}" font-size="${r3(U * 0.26)}" stroke-width="${r3(U * 0.06)}">${esc(w.agv_id)}</text>`
      + `<title>${esc(w.agv_id)} idle at node ${esc(w.node)} since ${esc(fmtStart(w.start))}</title></g>`);
  }
  layer.innerHTML = out.join('');
}

/** A closure in words, for its tooltip.  @param {import('../types.js').Closure} c */
function closureTitle(c) {
  const waits = (c.waiting_for || []).map(waitText).join(', ');
  return `closure ${c.id} (${c.state || 'active'}): ${closureWhat(c)}, ${fmtSpan(c.start, c.end)}`
    + `${c.reason ? ` — ${c.reason}` : ''}${waits ? `; waits for ${waits} to leave` : ''}`
    + `${(c.affected || []).length ? `; affects ${(c.affected || []).join(', ')}` : ''}; click to reopen`;
}

/** Closed lanes (a broad red band crossed at its middle) and closed nodes (a red disc
 *  crossed out); a pending closure (AGVs still have to leave) dashed and paler. */
export function drawClosures() {
  const g = state.geo; const layer = $('#layer-closures');
  if (!g) { layer.innerHTML = ''; return; }
  const U = g.U; const out = [];
  const q = U * 0.13;
  /** @param {number} x @param {number} y @param {number} k */
  const cross = (x, y, k) => `M${r3(x - k)} ${r3(y - k)}L${r3(x + k)} ${r3(y + k)}M${r3(x - k)} ${r3(y + k)}L${r3(x + k)} ${r3(y - k)}`;
  for (const c of state.closures.values()) {
    const cls = c.state === 'pending' ? ' pending' : '';
    const title = `<title>${esc(closureTitle(c))}</title>`;
    for (const l of c.lanes || []) {
      const a = nodeXY(g, l[0]); const b = nodeXY(g, l[1]);
      if (!a || !b) continue;
      const mx = (a[0] + b[0]) / 2; const my = (a[1] + b[1]) / 2;
      out.push(`<g class="closure closure-lane${cls}" data-closure="${esc(c.id)}" data-lane="${esc(l[0])}|${esc(l[1])}">`
        + `<path class="closure-band" d="M${r3(a[0])} ${r3(a[1])}L${r3(b[0])} ${r3(b[1])}" stroke-width="${r3(U * 0.16)}"/>`
        + `<path class="closure-x" d="${cross(mx, my, q)}" stroke-width="${r3(U * 0.05)}"/>${title}</g>`);
    }
    for (const n of c.nodes || []) {
      const p = nodeXY(g, n);
      if (!p) continue;
      out.push(`<g class="closure closure-node${cls}" data-closure="${esc(c.id)}" data-node="${esc(n)}">`
        + `<circle class="closure-disc" cx="${r3(p[0])}" cy="${r3(p[1])}" r="${r3(U * 0.27)}" stroke-width="${r3(U * 0.05)}"/>`
        + `<path class="closure-x" d="${cross(p[0], p[1], U * 0.15)}" stroke-width="${r3(U * 0.05)}"/>${title}</g>`);
    }
  }
  layer.innerHTML = out.join('');
}

/** Light up the holds held at state.time (on a tick of the slider, without a redraw). */
export function markHoldsNow() {
  for (const el of document.querySelectorAll('#layer-holds .hold-mark')) {
    const w = state.windows.get(/** @type {string} */ (/** @type {HTMLElement} */ (el).dataset.hold));
    if (w) el.classList.toggle('now', isNow(w, state.time));
  }
}

/** A route's steps from..to as a polyline, shifted sideways by `off` (map units) so that
 *  routes sharing a lane stay apart; corners are mitred.
 *  @param {Route} rt @param {number} [off] @param {number} [from] @param {number} [to] */
function routePathD(rt, off = 0, from = 0, to = Infinity) {
  /** @type {[number, number][]} */
  const pts = [];
  for (const s of (rt.steps || []).slice(from, to === Infinity ? undefined : to + 1)) {
    const p = nodeXY(state.geo, s.node);
    if (p && !(pts.length && pts[pts.length - 1][0] === p[0] && pts[pts.length - 1][1] === p[1])) pts.push(p);
  }
  if (!pts.length) return '';
  const out = [];
  /** @param {number[]} a @param {number[]} b @returns {[number, number]} */
  const normal = (a, b) => {
    const dx = b[0] - a[0]; const dy = b[1] - a[1]; const l = Math.hypot(dx, dy) || 1;
    return [-dy / l, dx / l];
  };
  for (let i = 0; i < pts.length; i++) {
    let x = pts[i][0]; let y = pts[i][1];
    if (off && pts.length > 1) {
      const n1 = i > 0 ? normal(pts[i - 1], pts[i]) : null;
      const n2 = i < pts.length - 1 ? normal(pts[i], pts[i + 1]) : null;
      let nx; let ny; let k = 1;
      if (n1 && n2) {
        nx = n1[0] + n2[0]; ny = n1[1] + n2[1];
        const l = Math.hypot(nx, ny);
        if (l < 1e-6) { nx = n1[0]; ny = n1[1]; } else {
          nx /= l; ny /= l; k = 1 / Math.max(0.35, nx * n1[0] + ny * n1[1]);
        }
      } else [nx, ny] = /** @type {[number, number]} */ (n1 || n2);
      x += nx * off * k; y += ny * off * k;
    }
    out.push(`${r3(x)} ${r3(y)}`);
  }
  return `M${out.join('L')}`;
}

/** @param {Route} rt */
function routeMarkup(rt) {
  const U = /** @type {NonNullable<typeof state.geo>} */ (state.geo).U;
  const col = agvColour(rt.agv_id);
  const off = ((agvSlot(rt.agv_id) % 5) - 2) * U * 0.075;
  const steps = rt.steps || [];
  const a = steps.length ? nodeXY(state.geo, steps[0].node) : null;
  const b = steps.length ? nodeXY(state.geo, steps[steps.length - 1].node) : null;
  const q = U * 0.2;
  // Execution: the released part solid, the rest (beyond released_until) dashed. A make-way
  // route (an idle AGV moved out of another's way) dotted, so it does not pass for a request.
  const last = steps.length - 1;
  const ru = typeof rt.released_until === 'number' ? Math.min(rt.released_until, last) : last;
  const line = rt.reason === 'make_way' ? 'route-line route-makeway' : 'route-line';
  const lines = ru < last
    ? `<path class="${line}" d="${routePathD(rt, off, 0, ru)}" stroke="${col}" vector-effect="non-scaling-stroke"/>`
      + `<path class="${line} route-horizon" d="${routePathD(rt, off, ru)}" stroke="${col}" vector-effect="non-scaling-stroke"><title>${esc(rt.agv_id)}: not released beyond step ${ru} (node ${esc(steps[ru].node)})</title></path>`
    : `<path class="${line}" d="${routePathD(rt, off)}" stroke="${col}" vector-effect="non-scaling-stroke"/>`;
  const why = reasonText(rt);
  return lines + executionMarks(rt, ru)
    + (a ? `<circle class="route-end" cx="${r3(a[0])}" cy="${r3(a[1])}" r="${r3(U * 0.14)}" fill="${col}" stroke-width="${r3(U * 0.04)}"/>` : '')
    + (b ? `<path class="route-end" d="M${r3(b[0])} ${r3(b[1] - q)}L${r3(b[0] + q)} ${r3(b[1])}L${r3(b[0])} ${r3(b[1] + q)}L${r3(b[0] - q)} ${r3(b[1])}z" fill="${col}" stroke-width="${r3(U * 0.04)}"/>` : '')
    + `<title>${esc(rt.agv_id)}${why ? ` (${esc(why)})` : ''}: ${esc(steps.length ? steps[0].node : '')} → ${esc(steps.length ? steps[steps.length - 1].node : '')}, ${esc(fmtT(rt.start_time))} – ${esc(fmtT(rt.arrival_time))}</title>`;
}

/** Who the route waits for (a dotted line from where it must stop to the awaited node) and
 *  where it is blocked (a red ring).  @param {Route} rt @param {number} ru released until */
function executionMarks(rt, ru) {
  const g = state.geo;
  const U = /** @type {NonNullable<typeof g>} */ (g).U; const steps = rt.steps || []; const out = [];
  const here = steps[ru] ? nodeXY(g, steps[ru].node) : null;
  if (rt.blocked && steps[rt.blocked.step]) {
    const p = nodeXY(g, steps[rt.blocked.step].node);
    if (p) out.push(`<circle class="route-blocked" cx="${r3(p[0])}" cy="${r3(p[1])}" r="${r3(U * 0.3)}" stroke-width="${r3(U * 0.07)}"><title>${esc(rt.agv_id)} blocked at step ${rt.blocked.step}${rt.blocked.by ? ` by ${esc(waitText(rt.blocked.by))}` : ''}</title></circle>`);
  }
  for (const w of rt.waiting_for || []) {
    const p = w.node !== undefined ? nodeXY(g, w.node) : (w.lane ? nodeXY(g, w.lane[0]) : null);
    if (!p || !here) continue;
    out.push(`<path class="route-wait" d="M${r3(here[0])} ${r3(here[1])}L${r3(p[0])} ${r3(p[1])}" stroke-width="${r3(U * 0.05)}" stroke-dasharray="${r3(U * 0.08)} ${r3(U * 0.08)}"><title>${esc(rt.agv_id)} waits for ${esc(waitText(w))}</title></path>`);
  }
  return out.join('');
}

/** @type {Map<string, { item: Route, el: SVGGElement, sel: boolean }>} agv → its route group */
const routeEls = new Map();
let routesShown = true;

/** The routes (unless the "routes" box is unticked), then the selection layer. */
export function drawRoutes() {
  const layer = $('#layer-routes');
  const show = !!state.geo && input('#show-routes').checked;
  if (!show || !routesShown) { layer.textContent = ''; routeEls.clear(); }
  routesShown = show;
  if (show) {
    const sel = state.selAgv;
    layer.setAttribute('class', sel ? 'has-sel' : '');
    syncKeyed(layer, routeEls, state.routes, (c) => {
      c.sel = sel === c.item.agv_id;
      c.el.setAttribute('class', `route${c.sel ? ' sel' : ''}`);
      c.el.dataset.agv = c.item.agv_id;
      if (c.item.reason && c.item.reason !== 'request') c.el.dataset.reason = c.item.reason;
      c.el.innerHTML = routeMarkup(c.item);
    }, (c) => {
      const on = sel === c.item.agv_id;
      if (on === c.sel) return;
      c.sel = on;
      c.el.setAttribute('class', `route${on ? ' sel' : ''}`);
    });
  }
  drawSelection();
}

/** The dry-run preview (dashed) and the ring round the selected node. */
export function drawSelection() {
  const g = state.geo; const layer = $('#layer-select');
  if (!g) { layer.innerHTML = ''; return; }
  const out = [];
  if (state.preview) {
    const d = routePathD(state.preview);
    if (d) out.push(`<path d="${d}" fill="none" stroke="#1d2533" stroke-width="${r3(g.U * 0.08)}" stroke-dasharray="${r3(g.U * 0.2)} ${r3(g.U * 0.14)}" stroke-linecap="round"><title>dry run for ${esc(state.preview.agv_id)} (not committed)</title></path>`);
  }
  if (state.selNode !== null) {
    const p = nodeXY(g, state.selNode);
    if (p) out.push(`<circle class="sel-ring" cx="${r3(p[0])}" cy="${r3(p[1])}" r="${r3(g.U * 0.42)}" stroke-width="${r3(g.U * 0.07)}"/>`);
  }
  layer.innerHTML = out.join('');
}
