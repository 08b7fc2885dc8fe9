// @ts-check
/* api — HTTP to the service's REST contract (v1), JSON in and out, with the API key: a
 * 401/403 asks for a key (key.js: the prompt main.js wires in) and tries again. URLs are
 * relative to the page, so the app may live under a path prefix. Never throws: the answer
 * says ok or the problem, and the caller (actions.js, sync.js) decides what to report.
 * Imports no view. */

import { askKey, forgetKey, getKey } from './key.js';
import { state } from './store.js';

/** @typedef {import('./types.js').ApiResult} ApiResult */

export const enc = encodeURIComponent;

/** The path of the shown map's resource, or of something under it.  @param {string} [suffix] */
export const mapPath = (suffix = '') => `v1/maps/${enc(String(state.mapId))}${suffix}`;

/** @param {Response} res @returns {Promise<any>} */
async function readBody(res) {
  if (res.status === 204) return null;
  const text = await res.text();
  if (!text) return null;
  try { return JSON.parse(text); } catch { return { detail: text }; }
}

/**
 * @param {'GET' | 'POST' | 'PUT' | 'PATCH' | 'DELETE'} method
 * @param {string} path relative to the page
 * @param {unknown} [body] sent as JSON
 * @returns {Promise<ApiResult>}
 */
export async function api(method, path, body) {
  for (let attempt = 0; attempt < 5; attempt++) {
    /** @type {Record<string, string>} */
    const headers = { Accept: 'application/json, application/problem+json' };
    if (body !== undefined) headers['Content-Type'] = 'application/json';
    const key = getKey();
    if (key) headers.Authorization = `Bearer ${key}`;
    let res;
    try {
      res = await fetch(path, {
        method, headers, body: body === undefined ? undefined : JSON.stringify(body),
        cache: 'no-store',
      });
    } catch (err) {
      return { ok: false, status: 0, problem: { title: 'Service unreachable',
        detail: `the request did not reach the service (${(err instanceof Error && err.message) || err})` } };
    }
    if (res.status === 401 || res.status === 403) {
      const pb = await readBody(res);
      const why = res.status === 401
        ? (key ? 'The service did not accept the stored key. ' : 'This service needs an API key for its /v1 endpoints. ')
        : `The key was refused (403${pb && pb.detail ? `: ${pb.detail}` : ''}). `;
      if (res.status === 403 || key) forgetKey();
      const next = await askKey(`${why}Enter a key to continue.`);
      if (!next) return { ok: false, status: res.status, problem: pb || { detail: 'an API key is needed' } };
      continue;
    }
    const data = await readBody(res);
    return res.ok ? { ok: true, status: res.status, data }
      : { ok: false, status: res.status, problem: data || { detail: res.statusText } };
  }
  return { ok: false, status: 401, problem: { detail: 'no accepted API key' } };
}
