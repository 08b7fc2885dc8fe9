// @ts-check
/* format — how values are shown: times, spans, headings, AGV colours, waits, why a route
 * was planned and problems as words, HTML escaping. Pure functions (no DOM), so
 * `node --test` can import them. */

/** @typedef {import('./types.js').Wait} Wait */
/** @typedef {import('./types.js').ApiResult} ApiResult */

const HEADINGS = /** @type {Record<string, number>} */ ({ E: 0, N: 90, W: 180, S: 270 });

/** Text made safe to put inside HTML (content or a quoted attribute).
 *  @param {unknown} v @returns {string} */
export const esc = (v) => String(v).replace(/[&<>"']/g, (c) => (
  /** @type {Record<string, string>} */ ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]));

/** Rounded to 3 decimals: short SVG attributes.  @param {number} v */
export const r3 = (v) => Math.round(v * 1000) / 1000;

/** Sort order of ids: "AGV2" before "AGV10".  @param {unknown} a @param {unknown} b */
export const byNatural = (a, b) => String(a).localeCompare(String(b), undefined, { numeric: true });

/**
 * A time in seconds as the page shows it. A window's bound may be open: `null`/`undefined`
 * and +Infinity read as `open`, -Infinity as `always`. Large values are Unix seconds (the
 * server's clock) and show as the local time of day with tenths.
 * @param {number | null | undefined} t
 * @param {{ open?: string, always?: string }} [words]
 * @returns {string}
 */
export function fmtT(t, { open = 'no end', always = 'always' } = {}) {
  if (t === null || t === undefined) return open;
  if (t === -Infinity) return always;
  if (t === Infinity) return open;
  if (Math.abs(t) >= 1e8) {
    const d = new Date(t * 1000);
    const p = (/** @type {number} */ n) => String(n).padStart(2, '0');
    return `${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())}.${Math.floor(d.getMilliseconds() / 100)}`;
  }
  return `${t.toFixed(2)} s`;
}

/** A window's start: an open start means it has always been held.
 *  @param {number | null | undefined} t */
export const fmtStart = (t) => fmtT(t, { open: 'always' });

/** A window's span, "start – end", either side possibly open.
 *  @param {number | null | undefined} start @param {number | null | undefined} end */
export const fmtSpan = (start, end) => `${fmtStart(start)} – ${fmtT(end)}`;

/** A duration in seconds, e.g. "7.50 s".  @param {number} seconds */
export const fmtDuration = (seconds) => `${seconds.toFixed(2)} s`;

/** A tick label of the time axis: whole seconds without ".00".
 *  @param {number} t @param {number} step the distance between ticks */
export const fmtTick = (t, step) => fmtT(Math.round(t / step) * step).replace(/\.00 s$/, ' s');

/** A tick distance of 1, 2, 2.5 or 5 times a power of ten, for about `n` ticks over `span`.
 *  @param {number} span @param {number} n */
export function niceStep(span, n) {
  const raw = span / Math.max(1, n);
  const p = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 2.5, 5, 10]) if (raw <= m * p) return m * p;
  return 10 * p;
}

/** A heading in degrees (0 = east, counter-clockwise) from "E"/"N"/"W"/"S" or a number;
 *  null when there is none.  @param {unknown} h @returns {number | null} */
export function headingDeg(h) {
  if (h === null || h === undefined || h === '') return null;
  if (typeof h === 'string' && h.toUpperCase() in HEADINGS) return HEADINGS[h.toUpperCase()];
  const n = Number(h);
  return Number.isFinite(n) ? n : null;
}

/** The shortest turn from one heading to another, in [-180, 180).
 *  @param {number} from @param {number} to */
export const turnDelta = (from, to) => ((to - from + 540) % 360) - 180;

/** @param {string} text 32-bit FNV-1a */
function fnv(text) {
  let h = 2166136261;
  for (const ch of String(text)) { h ^= /** @type {number} */ (ch.codePointAt(0)); h = Math.imul(h, 16777619) >>> 0; }
  return h;
}

/** A stable number per AGV: the trailing number of ids like "AGV7" (so AGV1, AGV2, … get
 *  far-apart hues by the golden angle), a hash otherwise. Same in every window.
 *  @param {unknown} id */
export function agvSlot(id) {
  const m = /^(.*?)(\d{1,9})$/.exec(String(id));
  return m ? Number(m[2]) : fnv(String(id));
}

/** @type {Map<unknown, string>} */
const colourCache = new Map();
/** The colour of an AGV (a CSS colour), the same for an id everywhere on the page.
 *  @param {unknown} id */
export function agvColour(id) {
  let c = colourCache.get(id);
  if (c) return c;
  const k = agvSlot(id);
  const m = /^(.*?)(\d{1,9})$/.exec(String(id));
  const shift = m && m[1] !== 'AGV' ? fnv(m[1]) % 360 : 0; // other prefixes, other hues
  const hue = (k * 137.508 + 250 + shift) % 360;
  const light = [58, 66, 50][k % 3];
  c = `oklch(${light}% 0.17 ${hue.toFixed(1)})`;
  colourCache.set(id, c);
  return c;
}

/** Who or what a route waits for, and where: "A at node 11", "hold 7 at lane 3–4".
 *  @param {Wait} w */
export function waitText(w) {
  const who = w.agv_id !== undefined ? w.agv_id
    : (w.hold_id !== undefined ? `hold ${w.hold_id}` : (w.closure_id !== undefined ? `closure ${w.closure_id}` : '?'));
  const where = w.node !== undefined ? `node ${w.node}` : (w.lane ? `lane ${w.lane[0]}–${w.lane[1]}` : '');
  return `${who}${where ? ` at ${where}` : ''}`;
}

/** Why a route was planned, in words; '' for a plain route request (most routes, so the
 *  page says nothing then): "making way for A", "re-planned".
 *  @param {{ reason?: string, for_agv?: string | null }} rt */
export function reasonText(rt) {
  if (rt.reason === 'make_way') return rt.for_agv ? `making way for ${rt.for_agv}` : 'making way';
  if (rt.reason === 'replan') return 're-planned';
  return '';
}

/** The make-way routes of a route request's answer, in words: "moved 2 AGVs out of the
 *  way: P, Q" (`each` says more of each than its id); '' when none moved. A dry run says
 *  what it would do.
 *  @param {import('./types.js').Route[] | undefined} made
 *  @param {{ dry?: boolean, each?: (m: import('./types.js').Route) => string }} [opts] */
export function madeWayText(made, { dry = false, each = (m) => m.agv_id } = {}) {
  if (!made || !made.length) return '';
  const n = made.length;
  return `${dry ? 'would move' : 'moved'} ${n} AGV${n === 1 ? '' : 's'} out of the way: ${made.map(each).join(', ')}`;
}

/** A refused request in words: a title from its problem type or status, the detail, and
 *  one line per invalid field ("start: field required").
 *  @param {ApiResult} r
 *  @returns {{ title: string, detail: string, errors: string[] }} */
export function problemText(r) {
  const p = /** @type {Record<string, any>} */ (r.problem || {});
  const type = String(p.type || '');
  let title;
  if (type.endsWith('/no-route')) title = 'No conflict-free route';
  else if (type.endsWith('/planning-budget-exceeded')) title = 'Planning budget exceeded';
  else if (type.endsWith('/limit-reached')) title = 'Limit reached';
  else if (r.status === 0) title = p.title || 'Service unreachable';
  else title = `${r.status} ${p.title || 'Error'}`;
  const errors = Array.isArray(p.errors) ? p.errors.map((/** @type {any} */ e) => {
    const loc = (Array.isArray(e.loc) ? e.loc : []).filter((/** @type {unknown} */ x) => x !== 'body').join(' › ');
    return loc ? `${loc}: ${e.msg}` : String(e.msg);
  }) : [];
  let detail = p.detail;
  if (detail && typeof detail !== 'string') detail = JSON.stringify(detail);
  return { title, detail: detail || '', errors };
}

/** A refused request in one line: what was asked, the problem's title and detail.
 *  @param {string} what @param {ApiResult} r */
export function refusalText(what, r) {
  const p = problemText(r);
  return `${what}: ${p.title}${p.detail ? ` — ${p.detail}` : ''}`;
}
