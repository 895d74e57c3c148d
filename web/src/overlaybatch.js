// Every responder's 95 % circle, icon and breadcrumbs drawn with a handful of draw calls however
// many responders there are: circles and icons are instanced (one shape drawn N times, each
// instance with its centre, size, heading and colours), the trails are two merged buffers. Software
// GL pays about a millisecond per draw call, and the main thread must not rebuild vertices every
// frame: a moving camera only rewrites a few numbers per responder (its icon's size on screen).

import * as THREE from 'three';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';
import { outline } from './colours.js';

// Draw order: circles over the cloud and the plan, trails over circles, icons over all.
const ORDER = { disc: 5, ring: 6, line: 7, dots: 8, icon: 10 };

// An instance: the shape's point (x, y) turned by `heading`, scaled by `size` (metres) and put at
// `centre`, in a colour: `colour` for the shape's body (part 1), `edge` for its halo (part 0).
const VERTEX = `
attribute float part;
attribute vec3 centre;
attribute float size;
attribute float heading;
attribute vec4 colour;
attribute vec4 edge;
varying vec4 vColour;
void main() {
  float c = cos(heading);
  float s = sin(heading);
  vec2 q = vec2(c * position.x - s * position.y, s * position.x + c * position.y) * size;
  vColour = mix(edge, colour, part);
  gl_Position = projectionMatrix * modelViewMatrix * vec4(centre + vec3(q, 0.0), 1.0);
}`;
const FRAGMENT = `
varying vec4 vColour;
void main() {
  gl_FragColor = vColour;
  #include <colorspace_fragment>
}`;

const instancedMaterial = () => new THREE.ShaderMaterial({
  vertexShader: VERTEX, fragmentShader: FRAGMENT, transparent: true, depthTest: false, depthWrite: false, side: THREE.DoubleSide,
});

// A shape's geometry with its `part` attribute (0 halo, 1 body).
function withPart(geometry, part) {
  const g = geometry.index ? geometry.toNonIndexed() : geometry;
  g.deleteAttribute('normal');
  g.deleteAttribute('uv');
  g.setAttribute('part', new THREE.BufferAttribute(new Float32Array(g.attributes.position.count).fill(part), 1));
  return g;
}

const flat = (points, scale = 1) => new THREE.ShapeGeometry(new THREE.Shape(points.map(([x, y]) => new THREE.Vector2(x * scale, y * scale))));
const ARROW = [[0.95, 0.5], [1.75, 0], [0.95, -0.5]];
const ARROW_EDGE = [[0.75, 0.78], [2.05, 0], [0.75, -0.78]];

// The icon of a team's shape, on the unit circle pointing east: the halo (the shape 1.45 times
// larger and the arrow's edge) first, then the shape and the arrow over it.
export function iconGeometry(shape) {
  const parts = [withPart(flat(outline(shape), 1.45), 0), withPart(flat(ARROW_EDGE), 0), withPart(flat(outline(shape)), 1), withPart(flat(ARROW), 1)];
  const merged = mergeGeometries(parts);
  for (const g of parts) g.dispose();
  return merged;
}

// One shape drawn once per responder: per-instance attributes grown by doubling.
class Instances {
  constructor(base, Kind, order, scene) {
    this.geometry = new THREE.InstancedBufferGeometry();
    for (const [name, attribute] of Object.entries(base.attributes)) this.geometry.setAttribute(name, attribute);
    this.geometry.instanceCount = 0;
    this.capacity = 0;
    this.grow(64);
    this.object = new Kind(this.geometry, instancedMaterial());
    this.object.frustumCulled = false;
    this.object.renderOrder = order;
    scene.add(this.object);
    this.count = 0;
  }

  grow(capacity) {
    const old = this.arrays;
    this.capacity = capacity;
    this.arrays = { centre: new Float32Array(capacity * 3), size: new Float32Array(capacity), heading: new Float32Array(capacity), colour: new Float32Array(capacity * 4), edge: new Float32Array(capacity * 4) };
    for (const [name, array] of Object.entries(this.arrays)) {
      if (old) array.set(old[name]);
      this.geometry.setAttribute(name, new THREE.InstancedBufferAttribute(array, array.length / capacity));
    }
  }

  begin() {
    this.count = 0;
  }

  add(centre, size, heading, colour, edge = colour) {
    if (this.count === this.capacity) this.grow(this.capacity * 2);
    const i = this.count;
    const a = this.arrays;
    a.centre[i * 3] = centre.x; a.centre[i * 3 + 1] = centre.y; a.centre[i * 3 + 2] = centre.z;
    a.size[i] = size;
    a.heading[i] = heading;
    a.colour.set(colour, i * 4);
    a.edge.set(edge, i * 4);
    this.count += 1;
  }

  end() {
    this.geometry.instanceCount = this.count;
    this.object.visible = this.count > 0;
    for (const name of Object.keys(this.arrays)) {
      const attribute = this.geometry.attributes[name];
      attribute.clearUpdateRanges();
      attribute.addUpdateRange(0, this.count * attribute.itemSize);
      attribute.needsUpdate = true;
    }
  }

  dispose(scene) {
    scene.remove(this.object);
    this.geometry.dispose();
    this.object.material.dispose();
  }
}

// A growable buffer of positions (xyz) and colours (rgba) drawn as one object (the trails).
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
    for (const attribute of [this.geometry.attributes.position, this.geometry.attributes.color]) {
      attribute.clearUpdateRanges();
      attribute.addUpdateRange(0, this.count * attribute.itemSize);
      attribute.needsUpdate = true;
    }
  }

  dispose(scene) {
    scene.remove(this.object);
    this.geometry.dispose();
    this.object.material.dispose();
  }
}

const material = (Material, options = {}) => new Material({ vertexColors: true, transparent: true, depthTest: false, depthWrite: false, ...options });

const circle = (segments) => outline(['circle', 0, 0], segments);

export class OverlayBatch {
  constructor(scene) {
    this.scene = scene;
    // 32 sides: a translucent fill (its outline is the ring's 64); software GL pays per triangle.
    const disc = new THREE.CircleGeometry(1, 32);
    this.discs = new Instances(withPart(disc, 1), THREE.Mesh, ORDER.disc, scene);
    const loop = circle(64);
    const segments = new Float32Array(loop.length * 6);
    loop.forEach(([x, y], i) => {
      const [nx, ny] = loop[(i + 1) % loop.length];
      segments.set([x, y, 0, nx, ny, 0], i * 6);
    });
    const ring = new THREE.BufferGeometry();
    ring.setAttribute('position', new THREE.BufferAttribute(segments, 3));
    this.rings = new Instances(withPart(ring, 1), THREE.LineSegments, ORDER.ring, scene);
    // One set of instances per team shape, made when a shape is first shown.
    this.icons = new Map();
    this.line = new Batch(THREE.LineSegments, material(THREE.LineBasicMaterial), ORDER.line, scene);
    this.dots = new Batch(THREE.Points, material(THREE.PointsMaterial, { size: 4, sizeAttenuation: false }), ORDER.dots, scene);
    // Trails change only with data: their buffers are refilled only when one did.
    this.trailKey = '';
  }

  iconsOf(shape) {
    let icons = this.icons.get(shape[0]);
    if (!icons) {
      icons = new Instances(iconGeometry(shape), THREE.Mesh, ORDER.icon, this.scene);
      this.icons.set(shape[0], icons);
    }
    return icons;
  }

  // Refills the instances from the shown responders (each with `group` (its position), `icon`
  // (its heading and on-screen size), `radius`, `shape`, `discColour`, `ringColour`,
  // `iconColour`, `edgeColour` and `trailGeometry`, as responders.js keeps them).
  update(shown) {
    this.discs.begin();
    this.rings.begin();
    for (const icons of this.icons.values()) icons.begin();
    for (const r of shown) {
      const at = r.group.position;
      this.discs.add(at, r.radius, 0, r.discColour);
      this.rings.add(at, r.radius, 0, r.ringColour);
      this.iconsOf(r.shape).add(at, r.icon.scale.x, r.icon.rotation.z, r.iconColour, r.edgeColour);
    }
    this.discs.end();
    this.rings.end();
    for (const icons of this.icons.values()) icons.end();
    const key = shown.map((r) => `${r.id}:${r.trailVersion}`).join(' ');
    if (key === this.trailKey) return;
    this.trailKey = key;
    this.line.begin();
    this.dots.begin();
    for (const r of shown) this.copyTrail(r.trailGeometry);
    this.line.end();
    this.dots.end();
  }

  // Vertices drawn per kind (for the tests and the benchmark).
  counts() {
    const icons = [...this.icons.values()].reduce((n, i) => n + i.count, 0);
    return { discs: this.discs.count, rings: this.rings.count, icons, line: this.line.count, dots: this.dots.count };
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
    const p = this.line.position;
    const c = this.line.colour;
    for (let k = 0; k + 1 < n; k += 1) {
      const j = (first + 2 * k);
      p.set(position.subarray(k * 3, k * 3 + 6), j * 3);
      c.set(colour.subarray(k * 4, k * 4 + 8), j * 4);
    }
  }

  dispose() {
    for (const b of [this.discs, this.rings, this.line, this.dots, ...this.icons.values()]) b.dispose(this.scene);
  }
}
