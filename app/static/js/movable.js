// @ts-check
/* movable — whether the service may move an AGV out of another's way while it stands idle
 * or parked (its `movable`, which matters on maps with `idle_agvs: make_way`): where the
 * page offers the switch, and the request that flips it. Pure (no DOM, no fetch), so
 * `node --test` can import it; the AGV list sends the request through api.js. */

/** @typedef {import('./types.js').MapResource} MapResource */

/** Whether the map's idle AGVs make way; on other maps `movable` changes nothing, so the
 *  page does not offer the switch there.  @param {MapResource | null | undefined} map */
export const makesWay = (map) => !!map && map.idle_agvs === 'make_way';

/**
 * The request that sets an AGV's `movable` (PATCH changes that attribute alone, not its
 * route or its windows): the method, the path under the map's (api.js mapPath) and the body.
 * @param {string} agv @param {boolean} movable
 * @returns {{ method: 'PATCH', path: string, body: { movable: boolean } }}
 */
export function movableRequest(agv, movable) {
  return { method: 'PATCH', path: `/agvs/${encodeURIComponent(agv)}`, body: { movable: !!movable } };
}
