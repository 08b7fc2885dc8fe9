// @ts-check
/* view/toast — a short message at the bottom of the page: a few seconds, longer for errors. */

import { problemText } from '../format.js';
import { $ } from './dom.js';

/** @typedef {import('../types.js').ApiResult} ApiResult */

/** @type {ReturnType<typeof setTimeout> | undefined} */
let toastTimer;

/** @param {string} msg @param {boolean} [err] */
export function toast(msg, err = false) {
  const el = $('#toast');
  el.textContent = msg;
  el.className = `toast${err ? ' toast--err' : ''}`;
  el.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { el.hidden = true; }, err ? 6000 : 3000);
}

/** A refused request, in words.  @param {string} what @param {ApiResult} r */
export function toastProblem(what, r) {
  const p = problemText(r);
  toast(`${what}: ${p.title}${p.detail ? ` — ${p.detail}` : ''}`, true);
}
