// @ts-check
/* view/key-dialog — asking for the API key with the page's <dialog> (main.js makes it the
 * prompt of key.js, which keeps the key: api.js asks when the service refuses a request),
 * and the "API key" button, shown while a key is kept. */

import { $ } from './dom.js';

/** Show the "API key" button when a key is kept.  @param {boolean} shown */
export function showKeyButton(shown) { $('#key-button').hidden = !shown; }

/** @type {Promise<string | null> | null} the open prompt: concurrent requests share it */
let keyPrompt = null;

/** Ask for a key, saying why. Resolves to the key typed, or null when cancelled.
 *  @param {string} reason @returns {Promise<string | null>} */
export function promptKey(reason) {
  if (keyPrompt) return keyPrompt;
  const dlg = /** @type {HTMLDialogElement} */ ($('#key-dialog'));
  const form = $('#key-form');
  const input = /** @type {HTMLInputElement} */ ($('#key-input'));
  const cancel = $('#key-cancel');
  $('#key-reason').textContent = reason;
  input.value = '';
  keyPrompt = new Promise((resolve) => {
    /** @param {string | null} key */
    const done = (key) => {
      dlg.removeEventListener('close', onClose);
      form.removeEventListener('submit', onSubmit);
      cancel.removeEventListener('click', onCancel);
      if (dlg.open) dlg.close();
      keyPrompt = null;
      if (key) showKeyButton(true);
      resolve(key || null);
    };
    /** @param {Event} e */
    const onSubmit = (e) => { e.preventDefault(); done(input.value.trim()); };
    const onCancel = () => done(null);
    const onClose = () => done(null);
    form.addEventListener('submit', onSubmit);
    cancel.addEventListener('click', onCancel);
    dlg.addEventListener('close', onClose);
    dlg.showModal();
    input.focus();
  });
  return keyPrompt;
}
