// The responder palette (no browser needed): a hundred colours, the first ones distinct for
// the common colour-vision deficiencies as well, every one readable on the dark background.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { PALETTE, PALETTE_SIZE, Assignments, worstDistance, views, SHAPES } from '../src/colours.js';

// OKLab distance of about 0.02 is a just-noticeable difference side by side.
const JND = 0.02;

function smallest(colours) {
  let min = Infinity;
  for (let i = 0; i < colours.length; i += 1) for (let j = 0; j < i; j += 1) min = Math.min(min, worstDistance(colours[i], colours[j]));
  return min;
}

test('a hundred distinct colours, the first twelve apart even with protan, deutan or tritan vision', () => {
  assert.equal(PALETTE.length, PALETTE_SIZE);
  assert.equal(new Set(PALETTE).size, PALETTE_SIZE);
  assert.ok(smallest(PALETTE.slice(0, 12)) >= 1.9 * JND, `first twelve: ${smallest(PALETTE.slice(0, 12))}`);
  assert.ok(smallest(PALETTE) >= 0.8 * JND, `all hundred: ${smallest(PALETTE)}`);
  for (const c of PALETTE) assert.ok(views(c)[0][0] >= 0.6, `#${c.toString(16)} is too dark for the background`);
});

test('responders get colours in the order they appear, teams get shapes', () => {
  const a = new Assignments();
  assert.notEqual(a.colour('engine-1'), a.colour('ladder-1'));
  assert.equal(a.colour('engine-1'), PALETTE[0]);
  assert.equal(a.shape('Engine'), SHAPES[0]);
  assert.equal(a.shape('Ladder'), SHAPES[1]);
  assert.equal(a.shape('Engine'), SHAPES[0]);
});
