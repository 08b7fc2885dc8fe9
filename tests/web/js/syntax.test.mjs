// Every module of the web view parses (`node --check`): the view modules touch the DOM and
// are not imported by the other tests, so a syntax error there would first show in a browser.
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { readdirSync } from 'node:fs';
import { join } from 'node:path';
import { test } from 'node:test';
import { fileURLToPath } from 'node:url';

const JS = fileURLToPath(new URL('../../../app/static/js/', import.meta.url));
const files = ['', 'view'].flatMap((d) => readdirSync(join(JS, d)).filter((f) => f.endsWith('.js')).map((f) => join(JS, d, f)));

test('every module of app/static/js parses', () => {
  assert.ok(files.length > 10, String(files.length));
  for (const f of files) {
    const r = spawnSync(process.execPath, ['--check', f], { encoding: 'utf8' });
    assert.equal(r.status, 0, `${f}: ${r.stderr}`);
  }
});
