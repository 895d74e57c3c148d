// Responders in the 3D view and in the side list: marker with heading, callsign label in the
// team colour, trail, 95 % uncertainty disc, a stale mark after 5 s without a message, and the
// list's "follow" and "go to level" actions.

import * as THREE from 'three';
import { CSS2DObject } from 'three/examples/jsm/renderers/CSS2DRenderer.js';

export const STALE_MS = 5000;
const TRAIL_POINTS = 200;
const PALETTE = [0xe6194b, 0x3cb44b, 0x4363d8, 0xf58231, 0x911eb4, 0x42d4f4, 0xf032e6, 0xbfef45, 0xfabed4, 0xffe119];

// The same team always gets the same colour.
export function teamColour(team) {
  let h = 0;
  for (const c of String(team ?? '')) h = (h * 31 + c.charCodeAt(0)) >>> 0;
  return PALETTE[h % PALETTE.length];
}

const hex = (c) => `#${c.toString(16).padStart(6, '0')}`;

class Responder {
  constructor(state, scene) {
    this.id = state.id;
    this.colour = teamColour(state.team);
    const material = new THREE.MeshStandardMaterial({ color: this.colour, emissive: this.colour, emissiveIntensity: 0.35 });
    this.marker = new THREE.Group();
    const body = new THREE.Mesh(new THREE.CylinderGeometry(0.25, 0.25, 1.7, 16), material);
    body.rotation.x = Math.PI / 2;
    body.position.z = 0.85;
    const nose = new THREE.Mesh(new THREE.ConeGeometry(0.18, 0.5, 12), material);
    nose.rotation.z = -Math.PI / 2;
    nose.position.set(0.45, 0, 1.4);
    this.heading = new THREE.Group();
    this.heading.add(body, nose);
    this.disc = new THREE.Mesh(
      new THREE.CircleGeometry(1, 48),
      new THREE.MeshBasicMaterial({ color: this.colour, transparent: true, opacity: 0.22, depthWrite: false, side: THREE.DoubleSide }),
    );
    this.disc.position.z = 0.05;
    this.labelElement = document.createElement('div');
    this.labelElement.className = 'label';
    this.labelElement.dataset.responder = state.id;
    this.labelElement.style.setProperty('--team', hex(this.colour));
    this.label = new CSS2DObject(this.labelElement);
    this.label.position.z = 2.1;
    this.marker.add(this.heading, this.disc, this.label);
    this.trailGeometry = new THREE.BufferGeometry();
    this.trailGeometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(TRAIL_POINTS * 3), 3));
    this.trail = new THREE.Line(this.trailGeometry, new THREE.LineBasicMaterial({ color: this.colour, transparent: true, opacity: 0.8 }));
    this.trail.frustumCulled = false;
    scene.add(this.marker, this.trail);
  }

  // Places the marker (and its disc) at a state or a replayed trail point.
  place(p) {
    this.marker.position.set(p.x, p.y, p.z);
    this.heading.rotation.z = p.heading ?? 0;
    const r = Math.max(p.radius95 ?? 0.5, 0.1);
    this.disc.scale.set(r, r, 1);
    this.level = p.level;
  }

  // Trail as [[x, y, z, level, t], ...], drawn a little above the floor.
  setTrail(points) {
    const last = points.slice(-TRAIL_POINTS);
    const array = this.trailGeometry.attributes.position.array;
    last.forEach((p, i) => array.set([p[0], p[1], p[2] + 0.1], i * 3));
    this.trailGeometry.setDrawRange(0, last.length);
    this.trailGeometry.attributes.position.needsUpdate = true;
  }

  // Sets the label's text only when it changes: a write is a new text node and a layout.
  setLabel(text) {
    if (this.labelText === text) return;
    this.labelText = text;
    this.labelElement.textContent = text;
  }

  dispose(scene) {
    scene.remove(this.marker, this.trail);
    this.labelElement.remove();
    this.item?.remove();
    this.item = null;
    // Geometries and materials hold GPU buffers until disposed.
    for (const object of [this.marker, this.trail]) {
      object.traverse((o) => {
        o.geometry?.dispose();
        o.material?.dispose();
      });
    }
  }
}

export class Responders {
  constructor(view, list, onGoToLevel) {
    this.view = view;
    this.list = list;
    this.onGoToLevel = onGoToLevel;
    this.items = new Map();
    this.visibleLevels = null;
    this.following = null;
    this.replaying = false;
    // For the browser tests: when each responder's marker last moved on screen (ms, epoch).
    this.movedAt = new Map();
    this.receivedAt = new Map();
    this.pendingMoves = new Set();
    this.listDirty = false;
    view.beforeFrame.push(() => this.frame());
    // A move counts as drawn once the frame with it has been rendered.
    view.afterFrame.push(() => this.drawn());
  }

  // A state from the live stream (snapshot or update); `receivedAt` is the local clock.
  upsert(state, receivedAt = Date.now()) {
    let r = this.items.get(state.id);
    if (!r) {
      r = new Responder(state, this.view.scene);
      this.items.set(state.id, r);
    }
    r.state = state;
    this.receivedAt.set(state.id, receivedAt);
    // Staleness counts from the server's message time, never later than now on our clock.
    r.lastSeen = Math.min(state.last_message_at ?? receivedAt, receivedAt);
    if (!this.replaying) {
      r.place(state);
      r.setTrail(state.trail ?? []);
      this.pendingMoves.add(state.id);
    }
    // The list is redrawn once per frame however many updates came in (50 responders: 50 a second).
    this.listDirty = true;
  }

  // Replay: puts every responder at its position at the replayed time.
  showReplay(positions) {
    for (const [id, p] of positions) {
      const r = this.items.get(id);
      if (!r) continue;
      r.place(p);
      r.setTrail(p.trail);
      this.pendingMoves.add(id);
    }
  }

  // Back to live: the last live state of each responder.
  showLive() {
    for (const r of this.items.values()) {
      r.place(r.state);
      r.setTrail(r.state.trail ?? []);
    }
  }

  clear() {
    for (const r of this.items.values()) r.dispose(this.view.scene);
    this.items.clear();
    this.following = null;
    this.listDirty = true;
  }

  setVisibleLevels(levels) {
    this.visibleLevels = levels;
  }

  follow(id) {
    this.following = this.following === id ? null : id;
    this.listDirty = true;
  }

  frame() {
    const now = Date.now();
    for (const r of this.items.values()) {
      const shown = !this.visibleLevels || this.visibleLevels.has(r.level);
      r.marker.visible = shown;
      r.trail.visible = shown;
      r.labelElement.style.display = shown ? '' : 'none';
      const stale = !this.replaying && now - r.lastSeen > STALE_MS;
      if (stale !== r.stale) {
        r.stale = stale;
        r.labelElement.classList.toggle('stale', stale);
        this.listDirty = true;
      }
      r.setLabel(r.state.callsign ?? r.id);
    }
    if (this.listDirty) this.renderList();
    // Follow: keep the camera's offset, move its target onto the responder.
    const followed = this.items.get(this.following);
    if (followed) {
      const target = followed.marker.position;
      const offset = this.view.camera.position.clone().sub(this.view.controls.target);
      this.view.controls.target.copy(target);
      this.view.camera.position.copy(target).add(offset);
    }
  }

  drawn() {
    if (this.pendingMoves.size === 0) return;
    const now = Date.now();
    for (const id of this.pendingMoves) this.movedAt.set(id, now);
    this.pendingMoves.clear();
  }

  // Each responder keeps its list item; only its texts and classes change.
  renderList() {
    this.listDirty = false;
    for (const r of this.items.values()) {
      if (!r.item) r.item = this.listItem(r);
      const s = r.state;
      const { item } = r;
      setText(item.name, s.callsign ?? r.id);
      setText(item.team, `${s.team ?? ''}${r.stale ? ' · stale' : ''}`);
      setText(item.meta, `level ${s.level} · ±${(s.radius95 ?? 0).toFixed(1)} m${s.converged ? '' : ' · converging'}`);
      item.li.classList.toggle('stale', Boolean(r.stale));
      item.follow.classList.toggle('on', this.following === r.id);
      if (item.li.parentNode !== this.list) this.list.append(item.li);
    }
  }

  listItem(r) {
    const li = document.createElement('li');
    li.dataset.responder = r.id;
    li.style.setProperty('--team', hex(r.colour));
    const title = document.createElement('div');
    title.innerHTML = '<strong></strong> <span class="meta"></span>';
    const meta = document.createElement('div');
    meta.className = 'meta';
    const follow = document.createElement('button');
    follow.textContent = 'Follow';
    follow.addEventListener('click', () => this.follow(r.id));
    const go = document.createElement('button');
    go.textContent = 'Go to level';
    go.addEventListener('click', () => this.onGoToLevel(r.level, r));
    li.append(title, meta, follow, go);
    return { li, name: title.querySelector('strong'), team: title.querySelector('.meta'), meta, follow, remove: () => li.remove() };
  }
}

function setText(element, text) {
  if (element.textContent !== text) element.textContent = text;
}
