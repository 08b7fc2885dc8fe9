// The web view's movable switch (app/static/js/movable.js): on which maps the page offers it,
// and the request that flips an AGV's `movable`.
import assert from 'node:assert/strict';
import { describe, test } from 'node:test';

import { makesWay, movableRequest } from '../../../app/static/js/movable.js';

describe('movable', () => {
  test('offered on maps whose idle AGVs make way only', () => {
    assert.equal(makesWay({ idle_agvs: 'make_way' }), true);
    assert.equal(makesWay({ idle_agvs: 'hold' }), false);
    assert.equal(makesWay({}), false); // a service without the field: they hold
    assert.equal(makesWay(null), false);
  });

  test('PATCH …/agvs/{agv} with the movable field alone, the id escaped', () => {
    assert.deepEqual(movableRequest('P', true), { method: 'PATCH', path: '/agvs/P', body: { movable: true } });
    assert.deepEqual(movableRequest('P', false), { method: 'PATCH', path: '/agvs/P', body: { movable: false } });
    assert.deepEqual(movableRequest('fork lift/2', true).path, '/agvs/fork%20lift%2F2');
  });
});
