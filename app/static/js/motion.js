// @ts-check
/* motion — where a vehicle is at a time: at a node (pending, waiting, rotating, parked) or
 * on the way along an arc, with the heading it points to. Positions along an arc follow the
 * vehicle profile (accelerating from a stop, braking into one) over the arc's length as the
 * map gives it, not the straight line between its nodes. Pure functions. */

import { fmtT, headingDeg, turnDelta } from './format.js';
import { arcLength, nodeXY } from './geometry.js';

/** @typedef {import('./types.js').Route} Route */
/** @typedef {import('./types.js').TimeWindow} TimeWindow */
/** @typedef {import('./types.js').Vehicle} Vehicle */
/** @typedef {import('./types.js').Geometry} Geometry */
/** @typedef {import('./types.js').NodeId} NodeId */

/**
 * What motion needs to know besides the route: the map's geometry and vehicle, and the
 * heading this page asked the route to start with (when the route does not say).
 * @typedef {{ geo: Geometry, vehicle: Vehicle, askedHeading?: string | number | null }} MotionContext
 */

/**
 * Where a vehicle is. `state` is 'pending' (before its start), 'waiting' (stopped at a node),
 * 'rotating', 'moving' (on an arc from → to, or passing a node) or 'parked' (at its goal).
 * `h` is the heading in degrees, counter-clockwise from east. x, y are drawing units.
 * @typedef {{ x: number, y: number, h: number, state: string, node?: NodeId,
 *   from?: NodeId, to?: NodeId }} Position
 */

/**
 * The share of an arc covered after a share `tau` of the time the vehicle spends on it.
 * Starting from a stop it accelerates, into a stop it brakes, else it keeps the speed; too
 * short to reach the speed, it turns round at a lower peak. Without acceleration limits
 * (or an arc of no length) the share of distance is the share of time.
 * @param {number} tau in [0, 1]
 * @param {number} L the arc's length
 * @param {Vehicle} vehicle
 * @param {boolean} stoppedStart whether it stood still at the arc's start
 * @param {boolean} stoppedEnd whether it stops at the arc's end
 * @returns {number} in [0, 1]
 */
export function fracAlong(tau, L, vehicle, stoppedStart, stoppedEnd) {
  const v = Number(vehicle.speed) || 1;
  const a = stoppedStart ? Number(vehicle.acceleration) || 0 : 0;
  const d = stoppedEnd ? Number(vehicle.deceleration) || 0 : 0;
  if (!(L > 0) || (!a && !d)) return tau;
  let ta = a ? v / a : 0; let td = d ? v / d : 0;
  let vp = v; let tc;
  if (v * ta / 2 + v * td / 2 <= L) tc = (L - v * ta / 2 - v * td / 2) / v;
  else { // too short to reach v: triangular (or one-sided) profile
    if (a && d) vp = Math.sqrt(2 * L * a * d / (a + d));
    else if (a) vp = Math.sqrt(2 * a * L); else vp = Math.sqrt(2 * d * L);
    ta = a ? vp / a : 0; td = d ? vp / d : 0; tc = 0;
  }
  const T = ta + tc + td;
  const t = tau * T;
  let s;
  if (t < ta) s = 0.5 * (vp / ta) * t * t;
  else if (t < ta + tc) s = vp * ta / 2 + vp * (t - ta);
  else { const u = T - t; s = td ? L - 0.5 * (vp / td) * u * u : vp * ta / 2 + vp * (t - ta); }
  return Math.min(1, Math.max(0, s / L));
}

/** The heading a route starts with: the resource's `start_heading` when it has one, else
 *  the one this page asked for.  @param {Route} rt @param {MotionContext} ctx */
export function startHeadingOf(rt, ctx) {
  if (rt.start_heading !== undefined && rt.start_heading !== null) return headingDeg(rt.start_heading);
  return ctx.askedHeading === undefined ? null : headingDeg(ctx.askedHeading);
}

/**
 * Where the vehicle of a route is at time t; null when the route has no steps or starts
 * at a node the map does not have.
 * @param {Route} rt @param {number} t @param {MotionContext} ctx @returns {Position | null}
 */
export function agvAt(rt, t, ctx) {
  const { geo, vehicle } = ctx;
  const st = rt.steps || [];
  const n = st.length;
  if (!n) return null;
  const p0 = nodeXY(geo, st[0].node);
  if (!p0) return null;
  const asked = startHeadingOf(rt, ctx);
  const h0 = headingDeg(st[0].heading_out) ?? asked ?? 0;
  if (t < st[0].atime) return { x: p0[0], y: p0[1], h: asked ?? h0, state: 'pending', node: st[0].node };
  // The last step it has reached by t.
  let lo = 0; let hi = n - 1;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (st[mid].atime <= t) lo = mid; else hi = mid - 1; }
  const s = st[lo];
  const p = nodeXY(geo, s.node) || p0;
  if (lo === n - 1 || s.dtime === null || s.dtime === undefined || t <= s.dtime) { // at the node
    const hin = headingDeg(s.heading_in) ?? (lo === 0 ? asked : null);
    const hout = headingDeg(s.heading_out);
    if (lo === n - 1) return { x: p[0], y: p[1], h: hin ?? h0, state: 'parked', node: s.node };
    const dwell = (s.dtime ?? s.atime) - s.atime;
    let h = hout ?? hin ?? h0;
    let state = s.tNode && dwell > 1e-6 ? 'waiting' : 'moving';
    if (hin !== null && hout !== null) { // it turns on the spot first, then waits
      const delta = turnDelta(hin, hout);
      const rot = Math.min(dwell, (Number(vehicle.rotation_time) || 0) * Math.abs(delta) / 90);
      if (Math.abs(delta) >= 1 && rot > 1e-6) {
        const k = Math.min(1, (t - s.atime) / rot);
        h = hin + delta * k;
        if (k < 1) state = 'rotating';
      }
    }
    return { x: p[0], y: p[1], h, state, node: s.node };
  }
  // On the arc to the next step.
  const nx = st[lo + 1];
  const q = nodeXY(geo, nx.node) || p;
  const T = nx.atime - s.dtime;
  const L = arcLength(geo, s.node, nx.node) ?? Math.hypot(q[0] - p[0], q[1] - p[1]);
  const k = T > 0 ? fracAlong((t - s.dtime) / T, L, vehicle, !!s.tNode, !!nx.tNode) : 1;
  const h = Math.atan2(-(q[1] - p[1]), q[0] - p[0]) * 180 / Math.PI;
  return { x: p[0] + (q[0] - p[0]) * k, y: p[1] + (q[1] - p[1]) * k, h, state: 'moving', from: s.node, to: nx.node };
}

/** What the vehicle is doing at t, in words ("moving 3 → 4", "parked at node 64 since …").
 *  @param {Route} rt @param {number} t @param {MotionContext} ctx */
export function statusText(rt, t, ctx) {
  const at = agvAt(rt, t, ctx);
  if (!at) return '';
  switch (at.state) {
    case 'pending': return `starts at ${fmtT(rt.start_time)} from node ${rt.steps[0].node}`;
    case 'parked': return `parked at node ${at.node} since ${fmtT(rt.arrival_time)}`;
    case 'waiting': return `waiting at node ${at.node}`;
    case 'rotating': return `rotating at node ${at.node}`;
    default:
      if (at.from !== undefined) return `moving ${at.from} → ${at.to}`;
      return String(at.node) === String(rt.steps[0].node) ? `leaving node ${at.node}` : `passing node ${at.node}`;
  }
}

/** Whether a window is held at time t (open bounds hold for ever).
 *  @param {TimeWindow} w @param {number} t */
export function isNow(w, t) {
  const s = w.start === null || w.start === undefined ? -Infinity : w.start;
  const e = w.end === null || w.end === undefined ? Infinity : w.end;
  return s <= t && t <= e;
}
