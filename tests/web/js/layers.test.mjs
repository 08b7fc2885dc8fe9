// The web view's layers, read from the modules' sources (app/static/js): the views call the
// controller (actions.js), never the service modules (api.js, sync.js, live.js); those and
// the controller import no view, they report, and main.js, the composition root, is the
// one module outside view/ that wires views in. Every import counts, JSDoc type imports
// (`import('../api.js')`) too: a type reaching across the layers is a dependency as well.
import assert from 'node:assert/strict';
import { readdirSync, readFileSync } from 'node:fs';
import { dirname, join, relative, resolve } from 'node:path';
import { describe, test } from 'node:test';
import { fileURLToPath } from 'node:url';

const JS = fileURLToPath(new URL('../../../app/static/js/', import.meta.url));

/** The modules, by their path under js/ ("api.js", "view/toast.js"). */
const modules = ['', 'view'].flatMap((d) => readdirSync(join(JS, d)).filter((f) => f.endsWith('.js')).map((f) => (d ? `${d}/${f}` : f)));

/** What a module's source imports, as paths under js/: `import … from`, `export … from`,
 *  bare `import '…'`, and `import('…')` (dynamic, or a JSDoc type).
 *  @param {string} source @param {string} name the module's path under js/ */
function importsOf(source, name) {
  const specs = [...source.matchAll(/(?:\bfrom\s*|\bimport\s*\(\s*|^\s*import\s*)['"]([^'"]+)['"]/gm)].map((m) => m[1]);
  return specs.filter((s) => s.startsWith('.'))
    .map((s) => relative(JS, resolve(dirname(join(JS, name)), s)).split('\\').join('/'));
}

/** The service modules: HTTP and the event stream. */
const SERVICE = new Set(['api.js', 'sync.js', 'live.js']);
const isView = (/** @type {string} */ m) => m.startsWith('view/');

/** The imports that break the layers, one line each.  @param {Map<string, string[]>} graph */
function layerBreaks(graph) {
  const out = [];
  for (const [m, deps] of graph) {
    for (const d of deps) {
      if (isView(m) && SERVICE.has(d)) out.push(`${m} imports ${d}: a view calls actions.js, not the service`);
      if (!isView(m) && m !== 'main.js' && isView(d)) out.push(`${m} imports ${d}: only main.js wires views in (report.js, key.js, live.js's hooks)`);
    }
  }
  return out;
}

const graph = new Map(modules.map((m) => [m, importsOf(readFileSync(join(JS, m), 'utf8'), m)]));

describe('web view layers', () => {
  test('no view imports api.js, sync.js or live.js; api.js, sync.js (and every module but main.js) import no view', () => {
    assert.deepEqual(layerBreaks(graph), []);
  });

  test('the views that act on the service go through the controller', () => {
    for (const v of ['view/agv-list.js', 'view/closure-form.js', 'view/closures.js', 'view/node-panel.js', 'view/route-form.js']) {
      assert.ok(graph.get(v)?.includes('actions.js'), `${v}: ${graph.get(v)}`);
    }
  });

  // The reader itself: it sees every kind of import, so the test above cannot pass by
  // finding none.
  test('the import reader sees what main.js and the views import', () => {
    assert.ok(modules.length > 20, String(modules.length));
    assert.ok(graph.get('main.js')?.includes('view/toast.js'));
    assert.ok(graph.get('main.js')?.includes('api.js'));
    assert.ok(graph.get('view/agv-list.js')?.includes('types.js')); // a JSDoc type import
    assert.deepEqual(importsOf("import { a } from '../api.js';\nexport { b } from './x.js';\nimport './side.js';\n/** @type {import('../sync.js').T} */", 'view/v.js'),
      ['api.js', 'view/x.js', 'view/side.js', 'sync.js']);
  });

  test('a view that calls the API, or a service module that shows something, is caught', () => {
    const bad = new Map([
      ['view/panel.js', ['api.js', 'actions.js', 'view/dom.js']],
      ['view/other.js', ['sync.js']],
      ['api.js', ['store.js', 'view/key-dialog.js']],
      ['sync.js', ['view/toast.js']],
      ['main.js', ['view/toast.js', 'api.js']],
    ]);
    assert.deepEqual(layerBreaks(bad).map((l) => l.split(':')[0]), [
      'view/panel.js imports api.js', 'view/other.js imports sync.js',
      'api.js imports view/key-dialog.js', 'sync.js imports view/toast.js',
    ]);
  });
});
