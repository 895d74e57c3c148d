// The floor plan (Lantern GeoJSON) as geometry, one group per level: walls extruded to the level
// height, doors, stairs between levels, floor slabs and rooms, semi-transparent over the point
// cloud. Each kind of a level is one merged mesh (a handful of draw calls per floor, however
// many walls). Rooms keep their names and outlines for labels and for "which room is he in".

import * as THREE from 'three';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';

const WALL_THICKNESS = 0.15;
const DOOR_HEIGHT = 2.1;

// Seen from above nothing needs light: unlit materials fill several times faster in software
// GL (a 1280 x 800 frame of walls: 168 ms lit, 72 ms unlit). The 3D view gets Lambert shading,
// the cheapest that still tells one wall face from the next.
const COLOURS = {
  wall: [0xc9d3e0, 0.7],
  door: [0x3ccf7a, 0.85],
  stairs: [0xf0a93a, 0.45],
  outline: [0x556070, 0.35],
  room: [0x7aa7d8, 0.14],
  not_allowed: [0xd8453a, 0.35],
  gtp: [0x38d4e6, 0.9],
};

const materials = (Material) => Object.fromEntries(Object.entries(COLOURS).map(([kind, [color, opacity]]) => [
  kind, new Material({ color, transparent: true, opacity, depthWrite: opacity > 0.6, side: THREE.DoubleSide }),
]));

// The plan view's layer (`cloudlayer.js`) is drawn into a texture whose bytes go to the canvas
// unchanged, as the point cloud writes them; three.js writes linear values into a texture, so these
// materials carry the sRGB numbers as if linear, and blend in the texture as on the canvas.
function layerMaterials() {
  const set = materials(THREE.MeshBasicMaterial);
  for (const [kind, [color]] of Object.entries(COLOURS)) {
    const srgb = new THREE.Color(color).getRGB({ r: 0, g: 0, b: 0 }, THREE.SRGBColorSpace);
    set[kind].color.setRGB(srgb.r, srgb.g, srgb.b, THREE.LinearSRGBColorSpace);
  }
  return set;
}

const MATERIALS = { flat: materials(THREE.MeshBasicMaterial), shaded: materials(THREE.MeshLambertMaterial), layer: layerMaterials() };

// Flat (plan view), shaded (3D) or layer materials for every mesh of the plan's groups.
export function setShaded(groups, shaded) {
  setMaterials(groups, shaded ? 'shaded' : 'flat');
}

// One set of the plan's materials by kind ('flat', 'shaded', 'layer').
export const planMaterials = (kind) => MATERIALS[kind];

export function setMaterials(groups, kind) {
  const set = MATERIALS[kind];
  for (const group of groups.values()) for (const mesh of group.children) mesh.material = set[mesh.userData.kind];
}

// A box from a to b (2D points), `height` tall, standing on z = `base`.
function segmentBox(a, b, base, height, thickness) {
  const dx = b[0] - a[0];
  const dy = b[1] - a[1];
  const geometry = new THREE.BoxGeometry(Math.hypot(dx, dy), thickness, height);
  geometry.rotateZ(Math.atan2(dy, dx));
  geometry.translate((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, base + height / 2);
  return geometry;
}

// A polygon ring extruded `depth` up from z = `base` (flat when `depth` is 0). Non-indexed, so
// that extruded and flat shapes merge together.
function prism(ring, base, depth) {
  const shape = new THREE.Shape(ring.map(([x, y]) => new THREE.Vector2(x, y)));
  const geometry = depth > 0
    ? new THREE.ExtrudeGeometry(shape, { depth, bevelEnabled: false })
    : new THREE.ShapeGeometry(shape);
  geometry.translate(0, 0, base);
  return geometry.index ? geometry.toNonIndexed() : geometry;
}

function pin(x, y, z) {
  const geometry = new THREE.CylinderGeometry(0.15, 0.15, 0.6, 12);
  geometry.rotateX(Math.PI / 2);
  geometry.translate(x, y, z + 0.3);
  return geometry;
}

function pairs(line) {
  const out = [];
  for (let i = 0; i + 1 < line.length; i += 1) out.push([line[i], line[i + 1]]);
  return out;
}

// The area-weighted centre of a ring (where the room's name goes).
function centroid(ring) {
  let a = 0; let cx = 0; let cy = 0;
  for (let i = 0; i + 1 < ring.length; i += 1) {
    const [x0, y0] = ring[i];
    const [x1, y1] = ring[i + 1];
    const cross = x0 * y1 - x1 * y0;
    a += cross; cx += (x0 + x1) * cross; cy += (y0 + y1) * cross;
  }
  if (Math.abs(a) < 1e-9) return ring[0];
  return [cx / (3 * a), cy / (3 * a)];
}

// Even-odd rule.
export function inside([x, y], ring) {
  let hit = false;
  for (let i = 0, j = ring.length - 1; i < ring.length; j = i, i += 1) {
    const [xi, yi] = ring[i];
    const [xj, yj] = ring[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) hit = !hit;
  }
  return hit;
}

// Builds a group per level; returns { groups: Map(level -> Group), levels, bounds, levelBounds,
// rooms: [{ level, name, ring, at: [x, y, z] }], counts }.
export function buildPlan(plan) {
  const levels = [...(plan.levels ?? [])].sort((a, b) => a.level - b.level);
  const byLevel = new Map(levels.map((l) => [l.level, l]));
  const parts = new Map(levels.map((l) => [l.level, {}]));
  const counts = { wall: 0, door: 0, stairs: 0, room: 0, outline: 0, not_allowed: 0, gtp: 0 };
  const rooms = [];
  for (const feature of plan.features ?? []) {
    const { kind, level } = feature.properties ?? {};
    const info = byLevel.get(level);
    if (!info || !feature.geometry) continue;
    const geometries = featureGeometries(kind, feature.geometry.coordinates, feature.properties, info, byLevel);
    if (!geometries) continue;
    counts[kind] += 1;
    const byKind = parts.get(level);
    (byKind[kind] ??= []).push(...geometries);
    if (kind === 'room') {
      const ring = feature.geometry.coordinates[0];
      const [x, y] = centroid(ring);
      rooms.push({ level, name: feature.properties.name ?? '', ring, at: [x, y, info.elevation] });
    }
  }
  const groups = new Map();
  const levelBounds = new Map();
  const bounds = new THREE.Box3();
  for (const l of levels) {
    const group = new THREE.Group();
    group.name = `level ${l.level}`;
    group.userData.level = l.level;
    for (const [kind, geometries] of Object.entries(parts.get(l.level))) {
      const mesh = new THREE.Mesh(mergeGeometries(geometries), MATERIALS.flat[kind]);
      mesh.userData.kind = kind;
      group.add(mesh);
      for (const g of geometries) g.dispose();
    }
    groups.set(l.level, group);
    const box = new THREE.Box3().setFromObject(group);
    levelBounds.set(l.level, box);
    bounds.union(box);
  }
  return { groups, levels, bounds, levelBounds, rooms, counts };
}

function featureGeometries(kind, coords, props, info, byLevel) {
  const z = info.elevation;
  switch (kind) {
    case 'wall':
      return pairs(coords).map(([a, b]) => segmentBox(a, b, z, info.height, WALL_THICKNESS));
    case 'door':
      return pairs(coords).map(([a, b]) => segmentBox(a, b, z, Math.min(DOOR_HEIGHT, info.height) + 0.05, WALL_THICKNESS * 1.6));
    case 'stairs': {
      const top = byLevel.get(props.to_level)?.elevation ?? z + info.height;
      return [prism(coords[0], Math.min(z, top), Math.abs(top - z) || 0.2)];
    }
    case 'outline':
      return [prism(coords[0], z - 0.1, 0.1)];
    case 'room':
      return [prism(coords[0], z + 0.02, 0)];
    case 'not_allowed':
      return [prism(coords[0], z + 0.03, 0)];
    case 'gtp':
      return [pin(coords[0], coords[1], z)];
    default:
      return null;
  }
}

// The room a point of a level is in, or null.
export function roomAt(rooms, level, x, y) {
  for (const room of rooms) if (room.level === level && inside([x, y], room.ring)) return room;
  return null;
}
