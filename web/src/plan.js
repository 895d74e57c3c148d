// The floor plan (Lantern GeoJSON) as 3D geometry, one group per level: extruded walls, doors,
// stairs between levels, floor slabs and rooms, all semi-transparent over the point cloud.

import * as THREE from 'three';

const WALL_THICKNESS = 0.15;
const DOOR_HEIGHT = 2.1;

const material = (color, opacity) =>
  new THREE.MeshStandardMaterial({ color, transparent: true, opacity, depthWrite: opacity > 0.6, side: THREE.DoubleSide });

const MATERIALS = {
  wall: material(0xc9d3e0, 0.55),
  door: material(0x3ccf7a, 0.7),
  stairs: material(0xf0a93a, 0.45),
  slab: material(0x556070, 0.35),
  room: material(0x7aa7d8, 0.18),
  notAllowed: material(0xd8453a, 0.35),
  gtp: material(0x38d4e6, 0.9),
};

// A box from a to b (2D points), `height` tall, standing on z = `base`.
function segmentBox(a, b, base, height, thickness, mat) {
  const dx = b[0] - a[0];
  const dy = b[1] - a[1];
  const length = Math.hypot(dx, dy);
  const mesh = new THREE.Mesh(new THREE.BoxGeometry(length, thickness, height), mat);
  mesh.position.set((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, base + height / 2);
  mesh.rotation.z = Math.atan2(dy, dx);
  return mesh;
}

// A polygon ring extruded `depth` up from z = `base`.
function prism(ring, base, depth, mat) {
  const shape = new THREE.Shape(ring.map(([x, y]) => new THREE.Vector2(x, y)));
  const geometry = depth > 0
    ? new THREE.ExtrudeGeometry(shape, { depth, bevelEnabled: false })
    : new THREE.ShapeGeometry(shape);
  const mesh = new THREE.Mesh(geometry, mat);
  mesh.position.z = base;
  return mesh;
}

function pairs(line) {
  const out = [];
  for (let i = 0; i + 1 < line.length; i += 1) out.push([line[i], line[i + 1]]);
  return out;
}

// Builds a group per level; returns { groups: Map(level -> Group), levels, bounds }.
export function buildPlan(plan) {
  const levels = [...(plan.levels ?? [])].sort((a, b) => a.level - b.level);
  const byLevel = new Map(levels.map((l) => [l.level, l]));
  const groups = new Map(levels.map((l) => {
    const group = new THREE.Group();
    group.name = `level ${l.level}`;
    group.userData.level = l.level;
    return [l.level, group];
  }));
  const counts = { wall: 0, door: 0, stairs: 0, room: 0, outline: 0, not_allowed: 0, gtp: 0 };
  for (const feature of plan.features ?? []) {
    const { kind, level } = feature.properties ?? {};
    const info = byLevel.get(level);
    const group = groups.get(level);
    if (!info || !group || !feature.geometry) continue;
    const z = info.elevation;
    const coords = feature.geometry.coordinates;
    const added = addFeature(kind, coords, feature.properties, info, byLevel, group, z);
    if (added) counts[kind] += 1;
  }
  const bounds = new THREE.Box3();
  for (const group of groups.values()) bounds.expandByObject(group);
  return { groups, levels, bounds, counts };
}

function addFeature(kind, coords, props, info, byLevel, group, z) {
  switch (kind) {
    case 'wall':
      for (const [a, b] of pairs(coords)) group.add(segmentBox(a, b, z, info.height, WALL_THICKNESS, MATERIALS.wall));
      return true;
    case 'door':
      for (const [a, b] of pairs(coords)) group.add(segmentBox(a, b, z, Math.min(DOOR_HEIGHT, info.height), WALL_THICKNESS * 1.6, MATERIALS.door));
      return true;
    case 'stairs': {
      const top = byLevel.get(props.to_level)?.elevation ?? z + info.height;
      group.add(prism(coords[0], Math.min(z, top), Math.abs(top - z) || 0.2, MATERIALS.stairs));
      return true;
    }
    case 'outline':
      group.add(prism(coords[0], z - 0.1, 0.1, MATERIALS.slab));
      return true;
    case 'room':
      group.add(prism(coords[0], z + 0.02, 0, MATERIALS.room));
      return true;
    case 'not_allowed':
      group.add(prism(coords[0], z + 0.03, 0, MATERIALS.notAllowed));
      return true;
    case 'gtp': {
      const pin = new THREE.Mesh(new THREE.CylinderGeometry(0.15, 0.15, 0.6, 12), MATERIALS.gtp);
      pin.rotation.x = Math.PI / 2;
      pin.position.set(coords[0], coords[1], z + 0.3);
      group.add(pin);
      return true;
    }
    default:
      return false;
  }
}
