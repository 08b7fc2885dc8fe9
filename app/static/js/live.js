// @ts-check
/* live — the map's Server-Sent Events: open the stream (with the API key as access_token),
 * apply each event to the store, re-read what an event does not carry (batched: one re-read
 * and one redraw for a burst of events), and reconnect after a drop, resuming from the last
 * event id. What the browser test reads goes to probe.js. What the user sees of the stream
 * (its state in the header, the event log, a map gone) goes through the hooks main.js wires
 * in (wireLive): no view here. */

import { api, enc, mapPath } from './api.js';
import { getKey } from './key.js';
import { probe } from './probe.js';
import { report } from './report.js';
import { applyEvent, notify, setLastEventId, state } from './store.js';
import { loadState, refreshAgvs } from './sync.js';

/**
 * @typedef {object} LiveHooks
 * @property {(kind: 'on' | 'off' | 'wait', text: string) => void} status the stream's state
 * @property {(id: string, type: string, data: unknown) => void} logged an event received
 * @property {() => Promise<void>} mapGone the shown map is gone from the service (show another)
 */

const EVENT_TYPES = ['route.committed', 'route.released', 'progress', 'hold.added',
  'hold.removed', 'agv.idle', 'agv.removed', 'reset',
  'route.retimed', 'route.advanced', 'route.blocked', 'hold.active',
  'closure.added', 'closure.active', 'closure.removed'];

/** @type {EventSource | null} the open stream */
let es = null;
/** Failed (re)connections in a row: the wait before the next one grows with it. */
let esRetry = 0;
/** @type {LiveHooks} until main.js wires the page in, nothing is shown */
let hooks = { status: () => {}, logged: () => {}, mapGone: async () => {} };

/** @param {LiveHooks} h */
export function wireLive(h) { hooks = h; }

/** What the events asked to re-read, not done yet. */
const pending = { agvs: /** @type {Set<string>} */ (new Set()), full: false, running: false, t: 0 };

export function closeEvents() {
  if (es) { es.close(); es = null; }
  hooks.status('off', 'offline');
}

/** Open the stream; `resume` (an event id) asks for what was missed since (the browser
 *  does that by itself on its own reconnects, with Last-Event-ID).
 *  @param {number | null} [resume] */
export function openEvents(resume = null) {
  if (es) es.close();
  const key = getKey();
  const q = [];
  if (key) q.push(`access_token=${enc(key)}`);
  if (resume !== null) q.push(`last_event_id=${enc(resume)}`);
  const url = mapPath('/events') + (q.length ? `?${q.join('&')}` : '');
  const stream = new EventSource(url);
  es = stream;
  hooks.status('wait', 'connecting');
  stream.onopen = () => {
    if (es !== stream) return;
    hooks.status('on', 'live');
    // Back after a drop without an event id to resume from (the browser sends
    // Last-Event-ID by itself once it has seen one): refetch, changes may have been missed.
    if (esRetry > 0 && resume === null && state.lastEventId === null) { pending.full = true; flushSoon(); }
    esRetry = 0;
  };
  stream.onerror = () => {
    if (es !== stream) return;
    if (stream.readyState === EventSource.CLOSED) {
      // The browser gave up (an HTTP error such as 401): check access, then start over.
      hooks.status('off', 'offline');
      stream.close();
      esRetry += 1;
      const delay = Math.min(15000, 1000 * 2 ** Math.min(4, esRetry));
      const seq = state.loadSeq;
      setTimeout(async () => {
        if (seq !== state.loadSeq || es !== stream) return;
        const r = await api('GET', mapPath());
        if (seq !== state.loadSeq || es !== stream) return;
        if (r.ok) openEvents(state.lastEventId);
        else if (r.status === 404) {
          report(`Map ${state.mapId} is no longer there.`, true);
          await hooks.mapGone();
        } else hooks.status('off', `offline (${r.status || 'no answer'})`);
      }, delay);
    } else {
      hooks.status('wait', 'reconnecting');
      esRetry += 1;
    }
  };
  const handler = (/** @type {MessageEvent} */ ev) => onEvent(ev);
  for (const t of EVENT_TYPES) stream.addEventListener(t, handler);
  stream.onmessage = handler;
}

/** @param {MessageEvent} ev */
function onEvent(ev) {
  const received = performance.now();
  let data = null;
  try { data = ev.data ? JSON.parse(ev.data) : null; } catch { data = ev.data; }
  let type = ev.type;
  // An unnamed event may wrap its type: {"type": …, "data": …}.
  if (type === 'message' && data && typeof data === 'object' && typeof data.type === 'string' && 'data' in data) {
    type = data.type; data = data.data;
  }
  const E = probe.__events;
  E.count += 1;
  E.lastId = ev.lastEventId || E.lastId;
  if (/^\d+$/.test(ev.lastEventId || '')) setLastEventId(Number(ev.lastEventId));
  E.log.push({ id: ev.lastEventId, type });
  if (E.log.length > 100) E.log.shift();
  hooks.logged(ev.lastEventId, type, data);
  const reread = applyEvent(type, data);
  for (const a of reread.agvs) pending.agvs.add(a);
  if (reread.full) pending.full = true;
  if (!pending.t) pending.t = received;
  flushSoon();
}

function flushSoon() {
  if (pending.running) return;
  pending.running = true;
  setTimeout(flush, 0);
}

/** Re-read what the events asked for, and redraw, until nothing is pending. */
async function flush() {
  try {
    while (pending.full || pending.agvs.size || pending.t) {
      const t = pending.t; pending.t = 0;
      const seq = state.loadSeq;
      if (pending.full) {
        pending.full = false; pending.agvs.clear();
        await loadState(seq);
      } else if (pending.agvs.size) {
        const agvs = [...pending.agvs]; pending.agvs.clear();
        await refreshAgvs(agvs);
      }
      if (seq !== state.loadSeq) break;
      notify('event');
      if (t) {
        requestAnimationFrame(() => setTimeout(() => { probe.__lastEventToPaintMs = performance.now() - t; }, 0));
      }
    }
  } finally { pending.running = false; }
}
