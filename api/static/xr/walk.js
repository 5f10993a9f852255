// Walking across the grid: which N/S/E/W moves a head path means. Pure (no DOM, no three.js): tests/xr runs it
// under node's test runner.
//
// Positions are in grid-local metres: x east from the grid's west edge, z south from its north edge (row 0 is the
// north row, as in the API). A cell is entered for a move only when the head is `margin` metres past the boundary
// (hysteresis: head sway on a boundary does not post E, W, E, W). A crossing into a diagonal cell, or several
// cells in one frame (tracking jumps), becomes single-cell moves in the order the head's straight path from the
// previous frame crossed the cell boundaries; a path through a corner exactly crosses the row boundary first (N/S
// before E/W).
"use strict";

export function cellAt(x, z, size, rows, cols) {
  const r = Math.floor(z / size), c = Math.floor(x / size);
  return r >= 0 && r < rows && c >= 0 && c < cols ? [r, c] : null;
}

// The moves from cell `from` to cell `to` along the segment p0 -> p1 ({x, z} in metres): each boundary between
// the two cells, ordered by where the segment crosses it (ties: the row boundary first).
export function movesBetween(from, to, p0, p1, size) {
  const dr = to[0] - from[0], dc = to[1] - from[1];
  const steps = [];
  const at = (v0, v1, edge) => (v1 === v0 ? 0.5 : Math.min(1, Math.max(0, (edge - v0) / (v1 - v0))));
  for (let i = 1; i <= Math.abs(dr); i++) {
    const edge = (dr > 0 ? from[0] + i : from[0] - i + 1) * size;
    steps.push({ t: at(p0.z, p1.z, edge), kind: 0, move: dr > 0 ? "S" : "N" });
  }
  for (let i = 1; i <= Math.abs(dc); i++) {
    const edge = (dc > 0 ? from[1] + i : from[1] - i + 1) * size;
    steps.push({ t: at(p0.x, p1.x, edge), kind: 1, move: dc > 0 ? "E" : "W" });
  }
  steps.sort((a, b) => a.t - b.t || a.kind - b.kind);
  return steps.map((s) => s.move);
}

export const DELTA = { N: [-1, 0], S: [1, 0], E: [0, 1], W: [0, -1] };

// Follows the head and says which moves to post. `expected` is the cell the service has the person in, plus the
// moves already posted and not yet answered; a crossing counts only out of that cell, so a head that is somewhere
// else (a refused move, the start of the round) posts nothing until it walks back into the person's cell.
export class WalkTracker {
  constructor(rows, cols, size, margin) {
    Object.assign(this, { rows, cols, size, margin: margin === undefined ? Math.min(0.3, size * 0.15) : margin });
    this.head = null; // the cell the head counts as being in (with hysteresis), or null off the grid
    this.last = null; // the previous position {x, z}
  }

  insideWithMargin(cell, x, z) {
    const s = this.size, m = this.margin;
    return x >= cell[1] * s - m && x < (cell[1] + 1) * s + m && z >= cell[0] * s - m && z < (cell[0] + 1) * s + m;
  }

  // One head position; returns the moves to post now (possibly none), given the person's expected cell.
  update(x, z, expected) {
    const p = { x, z }, p0 = this.last || p;
    this.last = p;
    if (this.head && this.insideWithMargin(this.head, x, z)) return [];
    const now = cellAt(x, z, this.size, this.rows, this.cols);
    const before = this.head;
    this.head = now;
    if (!before || !now || !expected || before[0] !== expected[0] || before[1] !== expected[1]) return [];
    return movesBetween(before, now, p0, p, this.size);
  }

  synced(expected) {
    return !!(this.head && expected && this.head[0] === expected[0] && this.head[1] === expected[1]);
  }
}
