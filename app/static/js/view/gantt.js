// @ts-check
/* view/gantt — the chart of node windows: a row per node that has windows (and the selected
 * one), a bar per window, the slider's time as a cursor. Only the rows in view are drawn;
 * Ctrl+wheel zooms the time axis, Shift+wheel pans it; a click on a row selects the node, a
 * click on the axis sets the time. */

import { agvColour, esc, fmtSpan, fmtT, fmtTick, niceStep, reasonText } from '../format.js';
import { notify, selectNode, setTime, state } from '../store.js';
import { $ } from './dom.js';

const GANTT = { rowH: 18, axisH: 24, labelW: 62, padR: 16 };
/** The colour of a closure's windows (a closed node), the map's closure red. */
const CLOSED = '#c62828';

/** @type {HTMLElement} */ let gBox;
/** The chart's size, kept by a ResizeObserver: reading it in a redraw would force a layout. */
const gSize = { w: 0, h: 0 };
/** The chart's scroll position (rows), kept by its scroll handler for the same reason. */
let gTop = 0;
/** The time window shown: what Ctrl+wheel zoomed to, or null to follow the whole span. */
let gView = /** @type {{ a: number, b: number } | null} */ (null);
/** @type {Element | null} */ let ganttCursor = null;

const gA = () => (gView ? gView.a : state.t0);
const gB = () => (gView ? gView.b : state.t1);
/** Time → x.  @param {number} t */
const gx = (t) => GANTT.labelW + (t - gA()) / (gB() - gA()) * (gSize.w - GANTT.labelW - GANTT.padR);
/** x → time.  @param {number} x */
const gt = (x) => gA() + (x - GANTT.labelW) / (gSize.w - GANTT.labelW - GANTT.padR) * (gB() - gA());

export function renderGantt() {
  const svgEl = $('#gantt-svg');
  if (!state.idx) return;
  const { rows } = state.idx;
  const W = gSize.w; const H = gSize.h;
  const total = GANTT.axisH + rows.length * GANTT.rowH;
  $('#gantt-spacer').style.height = `${Math.max(total, H)}px`;
  const top = gTop;
  svgEl.style.top = `${top}px`;
  svgEl.setAttribute('height', String(H));
  svgEl.setAttribute('width', String(W));
  svgEl.setAttribute('viewBox', `0 0 ${W} ${H}`);
  const plotL = GANTT.labelW; const plotR = W - GANTT.padR;
  const out = ['<defs><pattern id="g-hatch" width="5" height="5" patternUnits="userSpaceOnUse" patternTransform="rotate(45)"><rect width="5" height="5" fill="rgba(255,255,255,.0)"/><line x1="0" y1="0" x2="0" y2="5" stroke="rgba(255,255,255,.75)" stroke-width="2"/></pattern>'
    + '<pattern id="g-xhatch" width="6" height="6" patternUnits="userSpaceOnUse"><path d="M0 0L6 6M6 0L0 6" stroke="rgba(255,255,255,.8)" stroke-width="1.3"/></pattern></defs>'];
  const step = niceStep(gB() - gA(), (plotR - plotL) / 90);
  const ticks = [];
  for (let t = Math.ceil(gA() / step) * step; t <= gB(); t += step) ticks.push(t);
  for (const t of ticks) out.push(`<line class="g-tick" x1="${gx(t).toFixed(1)}" x2="${gx(t).toFixed(1)}" y1="${GANTT.axisH}" y2="${H}"/>`);
  const first = Math.max(0, Math.floor(top / GANTT.rowH));
  const last = Math.min(rows.length, Math.ceil((top + H - GANTT.axisH) / GANTT.rowH) + 1);
  const sel = state.selAgv;
  let bars = 0;
  for (let r = first; r < last; r++) {
    const key = rows[r];
    const y = GANTT.axisH + r * GANTT.rowH - top;
    const isSel = key === state.selNode;
    out.push(`<rect class="g-row${isSel ? ' sel' : r % 2 ? ' alt' : ''}" x="0" y="${y}" width="${W}" height="${GANTT.rowH}" data-node="${esc(key)}"/>`);
    out.push(`<text class="g-label${isSel ? ' sel' : ''}" x="${plotL - 8}" y="${y + GANTT.rowH / 2}">${esc(key)}</text>`);
    for (const w of state.windows.atNode(key)) {
      const s = w.start === null || w.start === undefined ? null : w.start;
      const e = w.end === null || w.end === undefined ? null : w.end;
      const x0 = s === null ? plotL : Math.max(plotL, gx(s));
      const x1 = e === null ? plotR : Math.min(plotR, gx(e));
      if (x1 < plotL || x0 > plotR) continue;
      const closed = w.kind === 'closure'; // held by a closure (its id in agv_id): red, crossed
      const col = closed ? CLOSED : agvColour(w.agv_id);
      const dim = sel && sel !== w.agv_id ? ' opacity="0.18"' : '';
      const cls = w.kind === 'route' && !w.tNode ? 'g-bar pass' : closed ? 'g-bar closed' : 'g-bar';
      const by = y + 3; const bh = GANTT.rowH - 6;
      const rtw = w.kind === 'route' ? state.routes.get(w.agv_id) : undefined;
      const why = rtw ? reasonText(rtw) : '';
      const title = `<title>${closed ? `closed (${esc(w.agv_id)})` : `${esc(w.agv_id)} · ${esc(w.kind)}${why ? ` (${esc(why)})` : ''}`} · node ${esc(w.node)}\n${esc(fmtSpan(w.start, w.end))}${w.atime !== null && w.atime !== undefined ? `\nat the node ${esc(fmtT(w.atime))} – ${esc(fmtT(w.dtime))}${w.tNode ? ' (stopped)' : ' (passing)'}` : ''}</title>`;
      out.push(`<g${dim} data-node="${esc(key)}"><rect class="${cls}" data-win="${esc(w.id)}" x="${x0.toFixed(1)}" y="${by}" width="${Math.max(1.5, x1 - x0).toFixed(1)}" height="${bh}" rx="2" fill="${col}" stroke="${col}"/>`
        + (w.kind === 'hold' ? `<rect class="g-bar hold" x="${x0.toFixed(1)}" y="${by}" width="${Math.max(1.5, x1 - x0).toFixed(1)}" height="${bh}" rx="2"/>` : '')
        + (closed ? `<rect class="g-bar closure" x="${x0.toFixed(1)}" y="${by}" width="${Math.max(1.5, x1 - x0).toFixed(1)}" height="${bh}" rx="2"/>` : '')
        + (w.kind === 'idle' ? `<text x="${(x0 + 4).toFixed(1)}" y="${y + GANTT.rowH / 2}" font-size="10" fill="#fff" dominant-baseline="central" font-weight="700">idle ${esc(w.agv_id)}</text>` : '')
        + (e === null ? `<path class="g-open" d="M${plotR} ${by - 1}l7 ${bh / 2 + 1}l-7 ${bh / 2 + 1}z" fill="${col}"/>` : '')
        + (s === null ? `<path class="g-open" d="M${plotL} ${by - 1}l-7 ${bh / 2 + 1}l7 ${bh / 2 + 1}z" fill="${col}"/>` : '')
        + `${title}</g>`);
      bars++;
    }
  }
  if (!rows.length) out.push(`<text class="g-empty" x="${W / 2}" y="${GANTT.axisH + 40}">No windows held on this map: request a route to see its node windows here.</text>`);
  // The axis on top (drawn last, so that rows scroll under it).
  out.push(`<rect class="g-axis-bg" x="0" y="0" width="${W}" height="${GANTT.axisH}"/><line class="g-axis" x1="0" x2="${W}" y1="${GANTT.axisH - 0.5}" y2="${GANTT.axisH - 0.5}"/>`);
  out.push(`<text class="g-tick-label" x="${plotL - 8}" y="${GANTT.axisH / 2 + 4}" style="text-anchor:end">node</text>`);
  for (const t of ticks) if (gx(t) > plotL + 16) out.push(`<text class="g-tick-label" x="${gx(t).toFixed(1)}" y="${GANTT.axisH / 2 + 4}">${esc(fmtTick(t, step))}</text>`);
  out.push(`<g id="g-cursor"><line class="g-cursor" x1="0" x2="0" y1="${GANTT.axisH - 6}" y2="${H}"/><path class="g-cursor-head" d="M-5 ${GANTT.axisH - 8}h10l-5 6z"/></g>`);
  svgEl.innerHTML = out.join('');
  svgEl.dataset.bars = String(bars);
  ganttCursor = svgEl.querySelector('#g-cursor');
  placeCursor();
  const nW = state.windows.size; const nN = state.windows.byNode.size;
  $('#gantt-summary').textContent = nW ? `${nW} window${nW === 1 ? '' : 's'} on ${nN} node${nN === 1 ? '' : 's'} · ${fmtT(gA())} – ${fmtT(gB())}${gView ? ' (zoomed)' : ''} · Ctrl+wheel zooms time` : '';
}

/** Move the time cursor to state.time (hidden outside the plot). */
export function placeCursor() {
  if (!ganttCursor) return;
  const x = gx(state.time);
  ganttCursor.setAttribute('transform', `translate(${x.toFixed(1)} 0)`);
  ganttCursor.setAttribute('display', x < GANTT.labelW - 0.5 || x > gSize.w - GANTT.padR + 0.5 ? 'none' : 'inline');
}

/** Scroll the chart to a node's row when it is out of view (after a click on the map).
 *  @param {string} key */
export function scrollToNode(key) {
  const i = state.idx ? state.idx.rows.indexOf(key) : -1;
  if (i < 0) return;
  const y = i * GANTT.rowH;
  if (y < gTop || y > gTop + gSize.h - GANTT.axisH - GANTT.rowH * 2) {
    gBox.scrollTop = Math.max(0, y - GANTT.rowH * 3);
    gTop = gBox.scrollTop;
    renderGantt();
  }
}

/** @param {WheelEvent} e */
function onWheel(e) {
  const zoom = e.ctrlKey || e.metaKey;
  const pan = !zoom && (e.shiftKey || Math.abs(e.deltaX) > Math.abs(e.deltaY));
  if (!zoom && !pan) return; // a plain wheel scrolls the rows
  e.preventDefault();
  const rect = gBox.getBoundingClientRect();
  const a = gA(); const b = gB(); const full = state.t1 - state.t0;
  let na; let nb;
  if (zoom) {
    const k = Math.exp(e.deltaY * 0.002);
    const at = gt(e.clientX - rect.left);
    const w = Math.min(full, Math.max(full / 5000, (b - a) * k));
    na = at - (at - a) * (w / (b - a)); nb = na + w;
  } else {
    const d = (e.shiftKey ? e.deltaY : e.deltaX) / (gSize.w - GANTT.labelW) * (b - a);
    na = a + d; nb = b + d;
  }
  if (na < state.t0) { nb += state.t0 - na; na = state.t0; }
  if (nb > state.t1) { na -= nb - state.t1; nb = state.t1; }
  gView = nb - na >= full * 0.999 ? null : { a: Math.max(state.t0, na), b: nb };
  $('#gantt-reset').hidden = !gView;
  renderGantt();
}

export function initGantt() {
  gBox = $('#gantt');
  gSize.w = gBox.clientWidth; gSize.h = gBox.clientHeight;
  new ResizeObserver(() => {
    const w = gBox.clientWidth; const h = gBox.clientHeight;
    if (w !== gSize.w || h !== gSize.h) { gSize.w = w; gSize.h = h; renderGantt(); }
  }).observe(gBox);
  let queued = false;
  gBox.addEventListener('scroll', () => {
    gTop = gBox.scrollTop;
    if (queued) return;
    queued = true;
    requestAnimationFrame(() => { queued = false; renderGantt(); });
  });
  gBox.addEventListener('wheel', onWheel, { passive: false });
  $('#gantt-reset').addEventListener('click', () => { gView = null; $('#gantt-reset').hidden = true; renderGantt(); });
  $('#gantt-svg').addEventListener('click', (e) => {
    const el = /** @type {HTMLElement | null} */ (/** @type {Element} */ (e.target).closest('[data-node]'));
    if (el) { selectNode(/** @type {string} */ (el.dataset.node)); notify('node'); return; }
    const rect = gBox.getBoundingClientRect();
    if (e.clientY - rect.top < GANTT.axisH && e.clientX - rect.left >= GANTT.labelW) {
      setTime(gt(e.clientX - rect.left));
      notify('time');
    }
  });
}
