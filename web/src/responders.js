// Responders on the view: a fixed-size icon (the team's shape in the responder's own colour,
// an arrow for the heading) over the true-size 95 % circle, breadcrumb trails that fade with
// age, and callsign labels grouped where they would overlap. The same icons serve the plan and
// the 3D view. Their status (fresh, late, lost, no motion) is worked out here for the board.

import * as THREE from 'three';
import { Assignments } from './colours.js';
import { LabelLayer, groupByDistance } from './labels.js';
import { roomAt } from './plan.js';
import { OverlayBatch } from './overlaybatch.js';

// Escalation: amber after LATE_MS without a fix, red after LOST_MS.
export const LATE_MS = 5000;
export const LOST_MS = 30_000;
// Icon size on screen (CSS px, across), at every zoom.
const ICON_PX = 22;
// Breadcrumbs kept per responder (at 1 Hz: more than five hours).
const MAX_BREADCRUMBS = 20_000;
// A breadcrumb fades to its floor over this many seconds of age.
const FADE_S = 600;
const FADE_FLOOR = 0.15;
const STATUS_COLOUR = { late: 0xffb020, lost: 0xff3b30, alarm: 0xff3b30, selected: 0xffffff, ok: 0x10141a, none: 0x10141a };

const rgba = (hex, alpha) => {
  const c = new THREE.Color(hex);
  return [c.r, c.g, c.b, alpha];
};

class Responder {
  constructor(state, colour, shape) {
    this.id = state.id;
    this.colour = colour;
    this.shape = shape;
    // Where the icon is (`group.position`, `group.visible`), its heading and its size on screen
    // (`icon.rotation.z`, `icon.scale.x`, metres) and the 95 % circle's radius: the overlay
    // batch (`overlaybatch.js`) draws all responders' icons and circles from these at once.
    this.group = new THREE.Object3D();
    this.icon = new THREE.Object3D();
    this.radius = 0.5;
    this.discColour = rgba(colour, 0.2);
    this.ringColour = rgba(colour, 0.95);
    this.iconColour = rgba(colour, 1);
    // The halo and the arrow's edge: dark normally, amber or red when escalated, white selected.
    this.edgeColour = rgba(STATUS_COLOUR.ok, 0.95);
    // Breadcrumbs: one buffer, drawn as dots and as a line; alpha in the colour (fading by age).
    this.breadcrumbs = [];
    this.trailGeometry = new THREE.BufferGeometry();
    this.allocateTrail(256);
    this.trailVersion = 0;
    this.trailColour = new THREE.Color(colour);
    this.status = 'none';
  }

  allocateTrail(capacity) {
    this.capacity = capacity;
    this.trailGeometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(capacity * 3), 3));
    this.trailGeometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(capacity * 4), 4));
  }

  // Places the icon and its circle at a state or a replayed point.
  place(p) {
    this.group.position.set(p.x, p.y, p.z + 0.05);
    this.icon.rotation.z = p.heading ?? 0;
    this.radius = Math.max(p.radius95 ?? 0.5, 0.1);
    this.level = p.level;
    this.shown = p;
  }

  // Adds the points of a live trail ([x, y, z, level, t], oldest first) that are newer than
  // the newest kept, so the whole incident's walk stays drawn, not just the server's last 60.
  extendBreadcrumbs(trail) {
    const newest = this.breadcrumbs.at(-1)?.[4] ?? -Infinity;
    for (const p of trail) if (p[4] > newest) this.breadcrumbs.push(p);
    if (this.breadcrumbs.length > MAX_BREADCRUMBS) this.breadcrumbs.splice(0, this.breadcrumbs.length - MAX_BREADCRUMBS);
  }

  // Draws `points` ([x, y, z, level, t]) with alpha falling with age relative to `now` (seconds).
  drawTrail(points, now = points.at(-1)?.[4] ?? 0) {
    if (points.length > this.capacity) {
      let capacity = this.capacity;
      while (capacity < points.length) capacity *= 2;
      this.allocateTrail(capacity);
    }
    const position = this.trailGeometry.attributes.position;
    const colour = this.trailGeometry.attributes.color;
    const c = this.trailColour;
    for (let i = 0; i < points.length; i += 1) {
      const p = points[i];
      position.array.set([p[0], p[1], p[2] + 0.08], i * 3);
      const alpha = Math.max(FADE_FLOOR, 1 - (now - p[4]) / FADE_S);
      colour.array.set([c.r, c.g, c.b, alpha], i * 4);
    }
    this.trailGeometry.setDrawRange(0, points.length);
    this.trailVersion += 1;
  }

  setEmphasis(key) {
    if (this.emphasis === key) return;
    this.emphasis = key;
    this.edgeColour = rgba(STATUS_COLOUR[key], 0.95);
  }

  setVisible(visible) {
    this.group.visible = visible;
  }

  dispose() {
    this.trailGeometry.dispose();
  }
}

export class Responders {
  constructor(view) {
    this.view = view;
    this.items = new Map();
    this.assign = new Assignments();
    this.visibleLevels = null;
    this.selected = null;
    this.following = null;
    this.replaying = false;
    this.rooms = [];
    this.listeners = [];
    this.labels = new LabelLayer(view.labelPlane, 'label');
    this.roomLabels = new LabelLayer(view.labelPlane, 'room-label');
    // For the browser tests and the latency figures: when each responder's icon last moved on
    // screen (ms, epoch), when its update arrived, and the seqs drawn.
    this.movedAt = new Map();
    this.receivedAt = new Map();
    // Frame counts when an update arrived and when it was drawn: one frame apart, never more.
    this.receivedFrame = new Map();
    this.drawnFrame = new Map();
    this.drawnSeqs = new Map();
    this.pendingMoves = new Set();
    // `npm run bench` sets these to arrays: [id, seq, ms] per update received and per fix drawn.
    this.receivedLog = null;
    this.drawnLog = null;
    this.scratch = new THREE.Vector3();
    this.batch = new OverlayBatch(view.overlayScene);
    view.warmUp(view.overlayScene);
    view.beforeFrame.push(() => this.scale());
    view.afterFrame.push(() => this.drawn());
  }

  // Something changed that the board shows (listeners redraw it, not every frame).
  onChange(listener) {
    this.listeners.push(listener);
  }

  // `now`: a commander's own action (select, follow, a change of mode) is shown at once; data
  // arriving may wait for the next batched redraw.
  changed(now = false) {
    for (const listener of this.listeners) listener(now);
  }

  setRooms(rooms) {
    this.rooms = rooms;
    this.view.invalidate();
  }

  roomOf(p) {
    return p ? roomAt(this.rooms, p.level, p.x, p.y) : null;
  }

  // A state from the live stream (snapshot or update); `receivedAt` is the local clock.
  upsert(state, receivedAt = Date.now()) {
    let r = this.items.get(state.id);
    if (!r) {
      r = new Responder(state, this.assign.colour(state.id), this.assign.shape(state.team));
      this.items.set(state.id, r);
      r.place(state);
      r.setVisible(!this.replaying && (!this.visibleLevels || this.visibleLevels.has(state.level)));
    }
    r.state = state;
    this.receivedAt.set(state.id, receivedAt);
    this.receivedFrame.set(state.id, this.view.frames);
    this.receivedLog?.push([state.id, state.seq, receivedAt]);
    // A fix counts from the server's message time, never later than now on our clock.
    r.lastFix = state.last_message_at == null ? null : Math.min(state.last_message_at, receivedAt);
    r.extendBreadcrumbs(state.trail ?? []);
    // Bookkeeping only: the icon and its trail are placed before the next frame, once however
    // many updates of it came in between.
    if (!this.replaying) {
      this.pendingMoves.add(state.id);
      this.view.invalidate();
    }
    this.changed();
  }

  // Before a frame: the responders updated since the last one, to their newest state.
  placeUpdated() {
    if (this.replaying) return;
    for (const id of this.pendingMoves) {
      const r = this.items.get(id);
      if (!r || r.placedSeq === r.state.seq) continue;
      r.placedSeq = r.state.seq;
      r.place(r.state);
      r.setVisible(!this.visibleLevels || this.visibleLevels.has(r.state.level));
      r.drawTrail(r.breadcrumbs);
    }
  }

  // Replay: every responder where it was at the replayed time; `positions`: id -> { point,
  // trail, now } (trail [x, y, z, level, at-seconds] up to that time, `now` in the same seconds).
  showReplay(positions) {
    for (const r of this.items.values()) {
      const p = positions.get(r.id);
      r.setVisible(Boolean(p));
      r.replayed = p?.point ?? null;
      if (!p) continue;
      r.place(p.point);
      r.drawTrail(p.trail, p.now);
      this.pendingMoves.add(r.id);
    }
    this.applyVisibility();
    this.view.invalidate();
    this.changed();
  }

  // Back to live: the last live state of each responder.
  showLive() {
    for (const r of this.items.values()) {
      r.replayed = null;
      r.place(r.state);
      r.drawTrail(r.breadcrumbs);
    }
    this.applyVisibility();
    this.view.invalidate();
    this.changed();
  }

  clear() {
    for (const r of this.items.values()) r.dispose();
    this.items.clear();
    this.assign = new Assignments();
    this.selected = null;
    this.following = null;
    this.labels.clear();
    this.view.invalidate();
    this.changed();
  }

  setVisibleLevels(levels) {
    this.visibleLevels = levels;
    this.applyVisibility();
  }

  applyVisibility() {
    for (const r of this.items.values()) {
      const present = !this.replaying || r.replayed;
      r.setVisible(Boolean(present) && (!this.visibleLevels || this.visibleLevels.has(r.level)));
    }
    this.view.invalidate();
  }

  select(id) {
    this.selected = id;
    this.view.invalidate();
    this.changed(true);
  }

  follow(id) {
    this.following = this.following === id ? null : id;
    this.changed(true);
    this.view.invalidate();
  }

  // Status at `now` (ms): 'none' (no fix yet), 'ok', 'late' (amber), 'lost' (red); in replay 'replay'.
  status(r, now = Date.now()) {
    if (this.replaying) return 'replay';
    if (r.lastFix == null) return 'none';
    const age = now - r.lastFix;
    if (age > LOST_MS) return 'lost';
    if (age > LATE_MS) return 'late';
    return 'ok';
  }

  // Re-evaluates every responder's status (once a second, and when data arrives); redraws
  // only when an icon's emphasis changed.
  tick(now = Date.now()) {
    let redraw = false;
    for (const r of this.items.values()) {
      r.status = this.status(r, now);
      const key = this.selected === r.id ? 'selected' : r.alarm ? 'alarm' : ({ late: 'late', lost: 'lost' }[r.status] ?? 'ok');
      if (key !== r.emphasis) {
        r.setEmphasis(key);
        redraw = true;
      }
    }
    if (redraw) this.view.invalidate();
  }

  // Per responder on each level shown: counts for the level bar.
  countByLevel() {
    const counts = new Map();
    for (const r of this.items.values()) {
      if (this.replaying && !r.replayed) continue;
      counts.set(r.level, (counts.get(r.level) ?? 0) + 1);
    }
    return counts;
  }

  // Before each frame: updated icons placed, icons to their fixed screen size; the followed
  // responder centred.
  scale() {
    this.placeUpdated();
    const followed = this.items.get(this.following);
    if (followed) {
      const target = followed.group.position;
      const controls = this.view.controls;
      const offset = this.view.camera.position.clone().sub(controls.target);
      controls.target.copy(target);
      this.view.camera.position.copy(target).add(offset);
    }
    const shown = [];
    for (const r of this.items.values()) {
      if (!r.group.visible) continue;
      const s = (ICON_PX / 2) * this.view.metresPerPixel(r.group.position);
      r.icon.scale.set(s, s, 1);
      shown.push(r);
    }
    this.batch.update(shown);
  }

  // After each frame: labels where the icons were drawn; moves counted as on screen.
  drawn() {
    this.placeLabels();
    if (this.pendingMoves.size === 0) return;
    const now = Date.now();
    for (const id of this.pendingMoves) {
      this.movedAt.set(id, now);
      this.drawnFrame.set(id, this.view.frames);
      const seq = this.items.get(id)?.state?.seq;
      if (seq == null) continue;
      const seqs = this.drawnSeqs.get(id) ?? [];
      if (seqs.at(-1) !== seq) {
        seqs.push(seq);
        this.drawnLog?.push([id, seq, now]);
      }
      if (seqs.length > 5000) seqs.shift();
      this.drawnSeqs.set(id, seqs);
    }
    this.pendingMoves.clear();
  }

  // Callsign labels, the most urgent first; icons closer than a label's reach share one label.
  placeLabels() {
    const origin = this.view.placeLabelPlane();
    const rank = { alarm: 0, lost: 1, late: 2, none: 3, ok: 4, replay: 4 };
    const shown = [];
    for (const r of this.items.values()) {
      if (!r.group.visible) continue;
      const at = this.view.toScreen(r.group.position, this.scratch);
      if (!at) continue;
      shown.push({ id: r.id, r, x: at.x, y: at.y, rank: r.alarm ? 0 : rank[r.status] ?? 4 });
    }
    shown.sort((a, b) => a.rank - b.rank || String(a.r.state.callsign).localeCompare(String(b.r.state.callsign)));
    for (const group of groupByDistance(shown)) {
      const [first] = group.members;
      const callsign = (m) => m.r.state.callsign ?? m.id;
      let text = callsign(first);
      if (group.members.length > 1) {
        const room = this.roomOf(first.r.shown);
        text = `${group.members.length} ${room?.name ? `at ${room.name}` : 'here'}`;
      }
      this.labels.show(`r:${first.id}`, text, group.x - origin.x, group.y - origin.y, (element) => {
        const single = group.members.length === 1;
        if (single) element.dataset.responder = first.id;
        else delete element.dataset.responder;
        const members = group.members.map((m) => m.id).join(' ');
        if (element.dataset.members !== members) element.dataset.members = members;
        const title = group.members.map(callsign).join(', ');
        if (element.title !== title) element.title = title;
        const team = `#${first.r.colour.toString(16).padStart(6, '0')}`;
        if (element.style.getPropertyValue('--team') !== team) element.style.setProperty('--team', team);
        element.classList.toggle('group', !single);
        element.classList.toggle('late', first.r.status === 'late');
        element.classList.toggle('lost', first.r.status === 'lost');
        element.classList.toggle('alarm', Boolean(first.r.alarm));
        element.classList.toggle('selected', group.members.some((m) => m.id === this.selected));
        // Near the right edge the label goes to the icon's left, so it is not cut off.
        element.classList.toggle('left', group.x > this.view.width - 130);
      });
    }
    this.labels.finish();
    // Room names of the levels shown, where the room is wide enough on screen for its name.
    for (const room of this.rooms) {
      if (!room.name || (this.visibleLevels && !this.visibleLevels.has(room.level))) continue;
      const at = this.view.toScreen(this.scratch.set(...room.at));
      if (!at) continue;
      const xs = room.ring.map((p) => p[0]);
      const metres = Math.max(...xs) - Math.min(...xs);
      if (metres / this.view.metresPerPixel(this.scratch.set(...room.at)) < 8 * room.name.length) continue;
      this.roomLabels.show(`${room.level}:${room.name}`, room.name, at.x - origin.x, at.y - origin.y);
    }
    this.roomLabels.finish();
  }
}
