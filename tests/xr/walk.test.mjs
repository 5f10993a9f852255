// The walking rules of the headset page (api/static/xr/walk.js), under node's test runner.
import { test } from "node:test";
import assert from "node:assert/strict";
import { WalkTracker, cellAt, movesBetween } from "../../api/static/xr/walk.js";

const S = 4; // metres a cell

test("cells: row from z (south), column from x (east); off the grid is null", () => {
  assert.deepEqual(cellAt(1, 1, S, 5, 9), [0, 0]);
  assert.deepEqual(cellAt(35.9, 19.9, S, 5, 9), [4, 8]);
  assert.equal(cellAt(-0.1, 1, S, 5, 9), null);
  assert.equal(cellAt(1, 20, S, 5, 9), null);
});

test("a diagonal crossing is ordered by where the straight path crossed; a corner exactly: N/S first", () => {
  assert.deepEqual(movesBetween([0, 0], [1, 1], { x: 2, z: 2 }, { x: 6, z: 6 }, S), ["S", "E"]);
  assert.deepEqual(movesBetween([0, 0], [1, 1], { x: 3.8, z: 2 }, { x: 4.6, z: 6 }, S), ["E", "S"]);
  assert.deepEqual(movesBetween([1, 1], [0, 0], { x: 4.5, z: 7 }, { x: 3, z: 3.5 }, S), ["W", "N"]);
  assert.deepEqual(movesBetween([0, 0], [0, 3], { x: 2, z: 2 }, { x: 14, z: 2 }, S), ["E", "E", "E"]);
  assert.deepEqual(movesBetween([2, 2], [0, 3], { x: 10, z: 10 }, { x: 13, z: 2 }, S), ["N", "E", "N"]);
});

test("one crossing posts one move; swaying on the boundary posts nothing more", () => {
  const w = new WalkTracker(5, 9, S);
  assert.deepEqual(w.update(2, 2, [0, 0]), []);
  assert.ok(w.synced([0, 0]));
  assert.deepEqual(w.update(4.1, 2, [0, 0]), []); // inside the margin
  assert.deepEqual(w.update(4.5, 2, [0, 0]), ["E"]);
  assert.deepEqual(w.update(3.9, 2, [0, 1]), []); // back over the line, within the margin
  assert.deepEqual(w.update(4.2, 2, [0, 1]), []);
  assert.deepEqual(w.update(3.5, 2, [0, 1]), ["W"]);
});

test("moves count only out of the person's cell: elsewhere (a refused move, the start) nothing is posted", () => {
  const w = new WalkTracker(5, 9, S);
  w.update(10, 2, [0, 0]); // standing in (0, 2), the person is in (0, 0)
  assert.ok(!w.synced([0, 0]));
  assert.deepEqual(w.update(14, 2, [0, 0]), []);
  assert.deepEqual(w.update(2, 2, [0, 0]), []); // walked back: in step again
  assert.ok(w.synced([0, 0]));
  assert.deepEqual(w.update(2, 6, [0, 0]), ["S"]);
  assert.deepEqual(w.update(2, -1, [1, 0]), []); // off the grid: no move (the service would refuse it)
  assert.deepEqual(w.update(2, 6, [1, 0]), []);
  assert.ok(w.synced([1, 0]));
});
