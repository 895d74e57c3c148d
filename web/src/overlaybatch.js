// Every responder's 95 % circle, icon and breadcrumbs drawn as five merged buffers, refilled
// before each frame from the responders' own (undrawn) meshes. Software GL pays about a
// millisecond per draw call: fifty responders drawn as eight meshes each took 400 calls, most
// of a frame; merged they take five however many responders there are.

import * as THREE from 'three';

// Draw order: circles over the cloud and the plan, trails over circles, icons over all.
const ORDER = { disc: 5, ring: 6, line: 7, dots: 8, icon: 10 };

// A growable buffer of positions (xyz) and colours (rgba) drawn as one object.
class Batch {
  constructor(Kind, material, order, scene) {
    this.geometry = new THREE.BufferGeometry();
    this.capacity = 0;
    this.grow(1024);
    this.object = new Kind(this.geometry, material);
    this.object.frustumCulled = false;
    this.object.renderOrder = order;
    scene.add(this.object);
    this.count = 0;
  }

  grow(capacity) {
    this.capacity = capacity;
    this.position = new Float32Array(capacity * 3);
    this.colour = new Float32Array(capacity * 4);
    this.geometry.setAttribute('position', new THREE.BufferAttribute(this.position, 3));
    this.geometry.setAttribute('color', new THREE.BufferAttribute(this.colour, 4));
  }

  begin() {
    this.count = 0;
  }

  // Room for `n` more vertices; returns the index of the first.
  reserve(n) {
    if (this.count + n > this.capacity) {
      let capacity = this.capacity;
      while (capacity < this.count + n) capacity *= 2;
      const [position, colour] = [this.position, this.colour];
      this.grow(capacity);
      this.position.set(position.subarray(0, this.count * 3));
      this.colour.set(colour.subarray(0, this.count * 4));
    }
    const first = this.count;
    this.count += n;
    return first;
  }

  end() {
    this.geometry.setDrawRange(0, this.count);
    this.geometry.attributes.position.needsUpdate = true;
    this.geometry.attributes.color.needsUpdate = true;
  }

  dispose(scene) {
    scene.remove(this.object);
    this.geometry.dispose();
    this.object.material.dispose();
  }
}

const material = (Material, options = {}) => new Material({ vertexColors: true, transparent: true, depthTest: false, depthWrite: false, ...options });

export class OverlayBatch {
  constructor(scene) {
    this.scene = scene;
    this.discs = new Batch(THREE.Mesh, material(THREE.MeshBasicMaterial, { side: THREE.DoubleSide }), ORDER.disc, scene);
    this.rings = new Batch(THREE.LineSegments, material(THREE.LineBasicMaterial), ORDER.ring, scene);
    this.line = new Batch(THREE.LineSegments, material(THREE.LineBasicMaterial), ORDER.line, scene);
    this.dots = new Batch(THREE.Points, material(THREE.PointsMaterial, { size: 4, sizeAttenuation: false }), ORDER.dots, scene);
    this.icons = new Batch(THREE.Mesh, material(THREE.MeshBasicMaterial, { side: THREE.DoubleSide }), ORDER.icon, scene);
    this.v = new THREE.Vector3();
    // Trails change only with data: their buffers are refilled only when one did.
    this.trailKey = '';
  }

  // Refills the buffers from the shown responders (each with `group`, `disc`, `ring`, `icon`
  // and `trailGeometry`, as responders.js keeps them).
  update(shown) {
    for (const b of [this.discs, this.rings, this.icons]) b.begin();
    for (const r of shown) {
      r.group.updateMatrixWorld(true);
      this.copyTriangles(this.discs, r.disc, r.discColour);
      this.copyLoop(this.rings, r.ring, r.ringColour);
      this.copyTriangles(this.icons, r.icon, null);
    }
    for (const b of [this.discs, this.rings, this.icons]) b.end();
    const key = shown.map((r) => `${r.id}:${r.trailVersion}`).join(' ');
    if (key === this.trailKey) return;
    this.trailKey = key;
    this.line.begin();
    this.dots.begin();
    for (const r of shown) this.copyTrail(r.trailGeometry);
    this.line.end();
    this.dots.end();
  }

  // A mesh's triangles (indexed or not) in world coordinates; colours from its own attribute or `rgba`.
  copyTriangles(batch, mesh, rgba) {
    const g = mesh.geometry;
    const position = g.attributes.position;
    const colour = g.attributes.color;
    const index = g.index;
    const n = index ? index.count : position.count;
    const first = batch.reserve(n);
    for (let k = 0; k < n; k += 1) {
      const i = index ? index.getX(k) : k;
      this.v.fromBufferAttribute(position, i).applyMatrix4(mesh.matrixWorld);
      batch.position.set([this.v.x, this.v.y, this.v.z], (first + k) * 3);
      if (rgba) batch.colour.set(rgba, (first + k) * 4);
      else batch.colour.set([colour.getX(i), colour.getY(i), colour.getZ(i), colour.getW(i)], (first + k) * 4);
    }
  }

  // A closed line's points as segments in world coordinates.
  copyLoop(batch, loop, rgba) {
    const position = loop.geometry.attributes.position;
    const n = position.count;
    const first = batch.reserve(2 * n);
    for (let k = 0; k < n; k += 1) {
      for (const [j, i] of [[2 * k, k], [2 * k + 1, (k + 1) % n]]) {
        this.v.fromBufferAttribute(position, i).applyMatrix4(loop.matrixWorld);
        batch.position.set([this.v.x, this.v.y, this.v.z], (first + j) * 3);
        batch.colour.set(rgba, (first + j) * 4);
      }
    }
  }

  // A trail (world coordinates already, its draw range the points in use): dots, and a line
  // through them as segments.
  copyTrail(geometry) {
    const n = geometry.drawRange.count === Infinity ? 0 : geometry.drawRange.count;
    if (n === 0) return;
    const position = geometry.attributes.position.array;
    const colour = geometry.attributes.color.array;
    const dot = this.dots.reserve(n);
    this.dots.position.set(position.subarray(0, n * 3), dot * 3);
    this.dots.colour.set(colour.subarray(0, n * 4), dot * 4);
    if (n < 2) return;
    const first = this.line.reserve(2 * (n - 1));
    for (let k = 0; k + 1 < n; k += 1) {
      for (const [j, i] of [[2 * k, k], [2 * k + 1, k + 1]]) {
        this.line.position.set(position.subarray(i * 3, i * 3 + 3), (first + j) * 3);
        this.line.colour.set(colour.subarray(i * 4, i * 4 + 4), (first + j) * 4);
      }
    }
  }

  dispose() {
    for (const b of [this.discs, this.rings, this.line, this.dots, this.icons]) b.dispose(this.scene);
  }
}
