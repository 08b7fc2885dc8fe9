// Where the web view draws a vehicle at a time (app/static/js/motion.js): along an arc by
// the arc's length as the map gives it (with acceleration from a stop and braking into
// one), at nodes while waiting or rotating, parked at the goal.
import assert from 'node:assert/strict';
import { describe, test } from 'node:test';

import { buildGeometry } from '../../../app/static/js/geometry.js';
import { agvAt, fracAlong, isNow, statusText } from '../../../app/static/js/motion.js';

/** Where and how, with y = -0 (a node at y 0, drawn at -y) read as 0. */
const where = (p) => ({ x: p.x, y: p.y || 0, state: p.state, node: p.node, h: p.h || 0 });
const close = (actual, expected, what = '') => assert.ok(Math.abs(actual - expected) < 1e-9,
  `${what} ${actual} is not ${expected}`);

/** Three nodes: A at (0, 0), B at (1, 0) one unit east, C at (1, 2) north of B. The arc
 *  A–B is 10 long (a long curve between near nodes); B–C has no length, so motion falls back
 *  to the straight line. */
const MAP = {
  id: 'm', kind: 'graph', node_count: 3, arc_count: 4,
  vehicle: { speed: 1, acceleration: 1, deceleration: 1, rotation_time: 1, clearance: 0.5 },
  nodes: [{ id: 'A', x: 0, y: 0 }, { id: 'B', x: 1, y: 0 }, { id: 'C', x: 1, y: 2 }],
  arcs: [{ from: 'A', to: 'B', length: 10, two_way: true }, { from: 'B', to: 'C', length: 0, two_way: false }],
};
const geo = buildGeometry(MAP);
const ctx = { geo, vehicle: MAP.vehicle };

/** From a stop at A to a stop at B along the 10-long arc: 1 s speeding up (0.5 covered),
 *  9 s at speed 1 (9), 1 s braking (0.5): 11 s in all. */
const longArc = { agv_id: 'AGV1', start_time: 0, arrival_time: 11, steps: [
  { node: 'A', atime: 0, dtime: 0, tNode: true, heading_in: null, heading_out: 'E' },
  { node: 'B', atime: 11, dtime: null, tNode: true, heading_in: 'E', heading_out: null },
] };

describe('along an arc', () => {
  test("the position follows the arc's length from the map, not the straight line", () => {
    // The drawing goes along the straight line A→B (x from 0 to 1): x is the share covered.
    const at = (t) => agvAt(longArc, t, ctx);
    close(at(1).x, 0.05, 'after speeding up for 1 s, 0.5 of 10:');
    close(at(3).x, 0.25, 'at speed, 2.5 of 10:');
    close(at(5.5).x, 0.5, 'halfway in time, halfway along:');
    close(at(6).x, 0.55, '5.5 of 10:');
    close(at(10).x, 0.95, 'braking starts at 9.5 of 10:');
    close(at(10.5).x, 1 - 0.125 / 10, 'braking, 0.125 left:');
    for (const t of [1, 3, 5.5, 10]) {
      assert.equal(at(t).state, 'moving');
      close(at(t).y, 0);
      close(at(t).h, 0, 'heading east:');
      assert.equal(at(t).from, 'A');
      assert.equal(at(t).to, 'B');
    }
    // With the straight line's length (1) it would have drifted: it could not even reach
    // full speed (a triangle of 1 s up and 1 s down), and after 1 s of the 11 it would be
    // at 1/11 of the way's time, ~1.7 % along, not 5 %.
    const straight = fracAlong(1 / 11, 1, MAP.vehicle, true, true);
    assert.ok(Math.abs(straight - 0.05) > 0.03, `straight ${straight}`);
  });

  test('parked at the goal from its arrival on', () => {
    for (const t of [11, 50]) {
      const p = agvAt(longArc, t, ctx);
      assert.deepEqual(where(p), { x: 1, y: 0, state: 'parked', node: 'B', h: 0 });
    }
  });

  test('a short arc: a triangular profile, never reaching the speed', () => {
    // L = 0.5 with a = d = 1: peak speed √0.5 after √0.5 s; a quarter of the time in,
    // 0.5·a·t² = 0.0625 covered, an eighth of the way.
    close(fracAlong(0.25, 0.5, MAP.vehicle, true, true), 0.125);
    close(fracAlong(0.5, 0.5, MAP.vehicle, true, true), 0.5);
    close(fracAlong(0.75, 0.5, MAP.vehicle, true, true), 0.875);
  });

  test('passing through (no stop at either end), or with no acceleration limits: linear', () => {
    close(fracAlong(0.3, 10, MAP.vehicle, false, false), 0.3);
    close(fracAlong(0.3, 10, { speed: 1 }, true, true), 0.3);
    close(fracAlong(0.3, 0, MAP.vehicle, true, true), 0.3); // no length: time share
  });

  test('from a stop only: speeding up, then at speed to the end', () => {
    // L = 10, a = 1: 1 s to speed (0.5), then 9.5 s at speed; 10.5 s in all.
    close(fracAlong(1 / 10.5, 10, MAP.vehicle, true, false), 0.05);
    close(fracAlong(5.5 / 10.5, 10, MAP.vehicle, true, false), 0.5);
  });

  test("an arc without a length in the map: the straight line's", () => {
    const north = { agv_id: 'N', start_time: 0, arrival_time: 1, steps: [
      { node: 'B', atime: 0, dtime: 0, tNode: false, heading_out: 'N' },
      { node: 'C', atime: 1, dtime: null, tNode: false, heading_in: 'N' },
    ] };
    const p = agvAt(north, 0.25, ctx);
    close(p.x, 1);
    close(p.y, -0.5); // drawn with y down: a quarter of the 2 up
    close(p.h, 90);
    assert.equal(p.state, 'moving');
  });
});

describe('at nodes', () => {
  /** Waits at B from 2 to 5 turning from east to north first (1 s per 90°), then on to C. */
  const turning = { agv_id: 'T', start_time: 0, arrival_time: 7, start_heading: 'E', steps: [
    { node: 'B', atime: 2, dtime: 5, tNode: true, heading_in: 'E', heading_out: 'N' },
    { node: 'C', atime: 7, dtime: null, tNode: true, heading_in: 'N', heading_out: null },
  ] };

  test('before its start: pending at the first node, with the start heading', () => {
    const p = agvAt(turning, 1, ctx);
    assert.deepEqual(where(p), { x: 1, y: 0, state: 'pending', node: 'B', h: 0 });
  });

  test('rotating on the spot, then waiting', () => {
    const a = agvAt(turning, 2.5, ctx);
    assert.equal(a.state, 'rotating');
    close(a.h, 45);
    const b = agvAt(turning, 3.5, ctx);
    assert.equal(b.state, 'waiting');
    close(b.h, 90);
    assert.deepEqual(where(b), { x: 1, y: 0, state: 'waiting', node: 'B', h: 90 });
  });

  test('the heading asked for by this page when the route does not carry one', () => {
    const { start_heading: _, ...withoutHeading } = turning;
    const asked = agvAt(withoutHeading, 1, { ...ctx, askedHeading: 'W' });
    assert.equal(asked.h, 180);
    // Not asked either: the heading it leaves with.
    assert.equal(agvAt(withoutHeading, 1, ctx).h, 90);
  });

  test('nothing to draw: no steps, or a start the map does not have', () => {
    assert.equal(agvAt({ ...turning, steps: [] }, 1, ctx), null);
    assert.equal(agvAt({ ...turning, steps: [{ node: 'Z', atime: 0, dtime: null }] }, 1, ctx), null);
  });
});

describe('in words', () => {
  test('what the vehicle does at a time', () => {
    assert.equal(statusText(longArc, -1, ctx), 'starts at 0.00 s from node A');
    assert.equal(statusText(longArc, 0, ctx), 'leaving node A');
    assert.equal(statusText(longArc, 4, ctx), 'moving A → B');
    assert.equal(statusText(longArc, 12, ctx), 'parked at node B since 11.00 s');
    assert.equal(statusText({ ...longArc, steps: [] }, 1, ctx), '');
  });
});

describe('windows held now', () => {
  test('inclusive bounds, open ones for ever', () => {
    assert.equal(isNow({ start: 1, end: 2 }, 1), true);
    assert.equal(isNow({ start: 1, end: 2 }, 2), true);
    assert.equal(isNow({ start: 1, end: 2 }, 2.01), false);
    assert.equal(isNow({ start: null, end: 2 }, -1e9), true);
    assert.equal(isNow({ start: 1, end: null }, 1e9), true);
    assert.equal(isNow({ start: 1 }, 0.5), false);
  });
});
