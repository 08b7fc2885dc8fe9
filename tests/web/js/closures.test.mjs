// The closures the web view knows (app/static/js/closures.js): indexed by node and by lane
// (either way round), in words, typed targets, and the request body of the confirm form.
import assert from 'node:assert/strict';
import { describe, test } from 'node:test';

import {
  ClosureStore, closureBody, closureWhat, laneKey, parseTarget,
} from '../../../app/static/js/closures.js';

const closure = (id, nodes = [], lanes = [], state = 'active') => ({
  id, nodes, lanes, start: 12, end: null, reason: 'spill', state, affected: [], waiting_for: [], replanned: [],
});

describe('ClosureStore', () => {
  test('indexed by node and by lane, a lane either way round', () => {
    const s = new ClosureStore();
    s.set(closure('c-1', [5], [[3, 4]]));
    s.set(closure('c-2', [], [[4, 3], [10, 2]]));
    assert.equal(s.size, 2);
    assert.deepEqual(s.atNode(5).map((c) => c.id), ['c-1']);
    assert.deepEqual(s.atNode('5').map((c) => c.id), ['c-1']); // node keys are strings
    assert.deepEqual(s.atLane(3, 4).map((c) => c.id).sort(), ['c-1', 'c-2']);
    assert.deepEqual(s.atLane(4, 3).map((c) => c.id).sort(), ['c-1', 'c-2']);
    assert.deepEqual(s.atLane(2, 10).map((c) => c.id), ['c-2']);
    assert.deepEqual(s.atNode(3), []); // a lane's ends are not closed nodes
  });

  test('a closure set again replaces its old indexes; deleted, it leaves none', () => {
    const s = new ClosureStore();
    s.set(closure('c-1', [5], [[3, 4]], 'pending'));
    s.set(closure('c-1', [6], [], 'active'));
    assert.equal(s.size, 1);
    assert.equal(s.get('c-1').state, 'active');
    assert.deepEqual(s.atNode(5), []);
    assert.deepEqual(s.atLane(3, 4), []);
    assert.deepEqual(s.atNode(6).map((c) => c.id), ['c-1']);
    s.delete('c-1');
    s.delete('c-1'); // twice: nothing
    assert.equal(s.size, 0);
    assert.equal(s.byNode.size + s.byLane.size, 0);
  });

  test('clear forgets everything', () => {
    const s = new ClosureStore();
    s.set(closure('c-1', [5], [[3, 4]]));
    s.clear();
    assert.equal(s.size, 0);
    assert.deepEqual(s.atLane(3, 4), []);
  });
});

describe('words and keys', () => {
  test('laneKey is the same either way, numbers in numeric order', () => {
    assert.equal(laneKey(3, 4), laneKey(4, 3));
    assert.equal(laneKey(10, 9), '9|10');
    assert.equal(laneKey('b', 'a'), 'a|b');
  });

  test('closureWhat names nodes and lanes', () => {
    assert.equal(closureWhat({ nodes: [12], lanes: [] }), 'node 12');
    assert.equal(closureWhat({ nodes: [], lanes: [[3, 4]] }), 'lane 3–4');
    assert.equal(closureWhat({ nodes: [5, 6], lanes: [[3, 4], [7, 8]] }), 'nodes 5, 6 and lanes 3–4, 7–8');
    assert.equal(closureWhat({}), 'nothing');
  });
});

describe('parseTarget', () => {
  const ids = new Set(['1', '2', '12', 'A-1', 'A-2']);
  const has = (t) => ids.has(t);
  const parse = (t) => (/^\d+$/.test(t) ? Number(t) : t);

  test('a node, or a lane with a dash, an en dash, a comma or a space', () => {
    assert.deepEqual(parseTarget(' 12 ', has, parse), { nodes: [12], lanes: [] });
    for (const t of ['1-2', '1 - 2', '1–2', '1,2', '1 2']) {
      assert.deepEqual(parseTarget(t, has, parse), { nodes: [], lanes: [[1, 2]] }, t);
    }
  });

  test("the map's ids win over a dash inside them", () => {
    assert.deepEqual(parseTarget('A-1', has, parse), { nodes: ['A-1'], lanes: [] });
    assert.deepEqual(parseTarget('A-1-A-2', has, parse), { nodes: [], lanes: [['A-1', 'A-2']] });
  });

  test('unknown ids still parse (the service says what is wrong); empty is nothing', () => {
    assert.deepEqual(parseTarget('98-99', has, parse), { nodes: [], lanes: [[98, 99]] });
    assert.deepEqual(parseTarget('99', has, parse), { nodes: [99], lanes: [] });
    assert.equal(parseTarget('  ', has, parse), null);
  });
});

describe('closureBody', () => {
  const lane = { nodes: [], lanes: [[3, 4]] };
  const f = (over = {}) => ({ reason: ' spill ', from: '', to: '', replan: false, ...over });

  test('open-ended from now by default: no start, end null', () => {
    assert.deepEqual(closureBody(lane, f()), { body: { nodes: [], lanes: [[3, 4]], end: null, reason: 'spill', replan: false } });
  });

  test('a start and an end, and replan', () => {
    const r = closureBody({ nodes: [5], lanes: [] }, f({ from: '10', to: '40.5', replan: true }));
    assert.deepEqual(r, { body: { nodes: [5], lanes: [], start: 10, end: 40.5, reason: 'spill', replan: true } });
  });

  test('refused: no number, or an end not after the start', () => {
    assert.match(closureBody(lane, f({ from: 'soon' })).error, /start/);
    assert.match(closureBody(lane, f({ to: 'later' })).error, /end/);
    assert.match(closureBody(lane, f({ from: '10', to: '10' })).error, /after the start/);
  });
});
