// The web view's formatting (app/static/js/format.js): times, spans, ticks, headings,
// colours, waits and problems in words. Run with `node --test tests/web/js/`.
import assert from 'node:assert/strict';
import { describe, test } from 'node:test';

import {
  agvColour, agvSlot, byNatural, esc, fmtDuration, fmtSpan, fmtStart, fmtT, fmtTick, headingDeg,
  madeWayText, niceStep, problemText, reasonText, turnDelta, waitText,
} from '../../../app/static/js/format.js';

describe('fmtT: a time in seconds', () => {
  test('map seconds with two decimals', () => {
    assert.equal(fmtT(0), '0.00 s');
    assert.equal(fmtT(7.456), '7.46 s');
    assert.equal(fmtT(-1.5), '-1.50 s');
    assert.equal(fmtT(12345.678), '12345.68 s');
  });
  test('open bounds read as words, which the caller may choose', () => {
    assert.equal(fmtT(null), 'no end');
    assert.equal(fmtT(undefined), 'no end');
    assert.equal(fmtT(Infinity), 'no end');
    assert.equal(fmtT(-Infinity), 'always');
    assert.equal(fmtT(null, { open: 'never' }), 'never');
    assert.equal(fmtT(-Infinity, { always: 'since ever' }), 'since ever');
  });
  test('Unix seconds (the server clock) as the local time of day, with tenths', () => {
    const t = new Date(2026, 11, 16, 7, 5, 9, 750).getTime() / 1000;
    assert.equal(fmtT(t), '07:05:09.7');
    assert.equal(fmtT(new Date(2026, 0, 1, 23, 59, 0, 0).getTime() / 1000), '23:59:00.0');
  });
});

describe('spans and durations', () => {
  test("a window's start: open means always", () => {
    assert.equal(fmtStart(null), 'always');
    assert.equal(fmtStart(undefined), 'always');
    assert.equal(fmtStart(2), '2.00 s');
  });
  test('a span, either side possibly open', () => {
    assert.equal(fmtSpan(1, 2.5), '1.00 s – 2.50 s');
    assert.equal(fmtSpan(null, 4), 'always – 4.00 s');
    assert.equal(fmtSpan(30, null), '30.00 s – no end');
    assert.equal(fmtSpan(null, undefined), 'always – no end');
  });
  test('a duration', () => {
    assert.equal(fmtDuration(7.5), '7.50 s');
    assert.equal(fmtDuration(0.125), '0.13 s');
  });
});

describe('the time axis', () => {
  test('tick distances are 1, 2, 2.5 or 5 times a power of ten', () => {
    assert.equal(niceStep(10, 5), 2);
    assert.equal(niceStep(37, 4), 10);
    assert.equal(niceStep(0.9, 4), 0.25);
    assert.equal(niceStep(4000, 8), 500);
    assert.equal(niceStep(3, 0), 5); // fewer than one tick asked: one over the span
  });
  test('tick labels drop ".00" on whole seconds and the float noise of the steps', () => {
    assert.equal(fmtTick(10, 5), '10 s');
    assert.equal(fmtTick(2.5, 2.5), '2.50 s');
    assert.equal(fmtTick(0.1 + 0.2, 0.1), '0.30 s');
    assert.equal(fmtTick(3 * 0.1 * 10, 1), '3 s');
  });
});

describe('headings', () => {
  test('compass letters and degrees, any case', () => {
    assert.equal(headingDeg('E'), 0);
    assert.equal(headingDeg('N'), 90);
    assert.equal(headingDeg('w'), 180);
    assert.equal(headingDeg('S'), 270);
    assert.equal(headingDeg(45), 45);
    assert.equal(headingDeg('-30'), -30);
  });
  test('none, or nothing readable, is null', () => {
    assert.equal(headingDeg(null), null);
    assert.equal(headingDeg(undefined), null);
    assert.equal(headingDeg(''), null);
    assert.equal(headingDeg('NE'), null);
  });
  test('the shortest turn between headings', () => {
    assert.equal(turnDelta(0, 90), 90);
    assert.equal(turnDelta(0, 270), -90);
    assert.equal(turnDelta(350, 10), 20);
    assert.equal(turnDelta(10, 350), -20);
    assert.equal(turnDelta(90, 270), -180);
    assert.equal(turnDelta(180, 180), 0);
  });
});

describe('AGVs', () => {
  test('slots: the trailing number of an id, else a stable hash', () => {
    assert.equal(agvSlot('AGV7'), 7);
    assert.equal(agvSlot('forklift-3'), 3);
    assert.equal(agvSlot('crew'), agvSlot('crew'));
    assert.notEqual(agvSlot('crew'), agvSlot('crow'));
  });
  test('colours: the same for an id every time, different for neighbours', () => {
    assert.equal(agvColour('AGV1'), agvColour('AGV1'));
    assert.match(agvColour('AGV1'), /^oklch\(\d+% 0\.17 \d+(\.\d)?\)$/);
    assert.notEqual(agvColour('AGV1'), agvColour('AGV2'));
    assert.notEqual(agvColour('AGV1'), agvColour('X1')); // another prefix, another hue
  });
  test('natural order of ids', () => {
    assert.deepEqual(['AGV10', 'AGV2', 'AGV1', 'B'].sort(byNatural), ['AGV1', 'AGV2', 'AGV10', 'B']);
  });
});

describe('words', () => {
  test('what a route waits for', () => {
    assert.equal(waitText({ agv_id: 'A', node: 11 }), 'A at node 11');
    assert.equal(waitText({ hold_id: 7, lane: [3, 4] }), 'hold 7 at lane 3–4');
    assert.equal(waitText({ closure_id: 'c1' }), 'closure c1');
    assert.equal(waitText({}), '?');
  });
  test('a refused request: title by problem type or status, detail, fields', () => {
    const noRoute = problemText({ ok: false, status: 409, problem: {
      type: '/problems/no-route', title: 'No route', detail: 'the goal is held' } });
    assert.deepEqual(noRoute, { title: 'No conflict-free route', detail: 'the goal is held', errors: [] });
    const invalid = problemText({ ok: false, status: 422, problem: {
      title: 'Unprocessable', errors: [{ loc: ['body', 'start'], msg: 'field required' }, { msg: 'bad' }] } });
    assert.equal(invalid.title, '422 Unprocessable');
    assert.deepEqual(invalid.errors, ['start: field required', 'bad']);
    const down = problemText({ ok: false, status: 0, problem: { title: 'Service unreachable', detail: 'x' } });
    assert.equal(down.title, 'Service unreachable');
    assert.equal(problemText({ ok: false, status: 500, problem: { detail: { a: 1 } } }).detail, '{"a":1}');
    assert.equal(problemText({ ok: false, status: 404 }).title, '404 Error');
  });
  test('HTML escaping', () => {
    assert.equal(esc(`<b class="x">Tom & 'Jerry'</b>`), '&lt;b class=&quot;x&quot;&gt;Tom &amp; &#39;Jerry&#39;&lt;/b&gt;');
    assert.equal(esc(12), '12');
  });
});

describe('why a route was planned, and whom a request moved (idle AGVs make way)', () => {
  test('a make-way route names the AGV it made way for; a re-plan says so; a request nothing', () => {
    assert.equal(reasonText({ reason: 'make_way', for_agv: 'A' }), 'making way for A');
    assert.equal(reasonText({ reason: 'make_way', for_agv: null }), 'making way');
    assert.equal(reasonText({ reason: 'replan', for_agv: null }), 're-planned');
    assert.equal(reasonText({ reason: 'request', for_agv: null }), '');
    assert.equal(reasonText({}), ''); // a route from a service without the field
  });
  test("a request's made_way in words: how many, and who; dry runs say what they would do", () => {
    assert.equal(madeWayText([{ agv_id: 'P' }]), 'moved 1 AGV out of the way: P');
    assert.equal(madeWayText([{ agv_id: 'Q' }, { agv_id: 'P' }]), 'moved 2 AGVs out of the way: Q, P');
    assert.equal(madeWayText([{ agv_id: 'P' }], { dry: true }), 'would move 1 AGV out of the way: P');
    const where = (m) => `${m.agv_id} ${m.steps[0].node} → ${m.steps[m.steps.length - 1].node}`;
    assert.equal(madeWayText([{ agv_id: 'P', steps: [{ node: 6 }, { node: 12 }, { node: 18 }] }], { each: where }),
      'moved 1 AGV out of the way: P 6 → 18');
    assert.equal(madeWayText([]), '');
    assert.equal(madeWayText(undefined), '');
  });
});
