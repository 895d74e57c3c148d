// The prior map as an overlay: one hexagon per visited cell of a level, coloured by the sum of
// its transition counters on a log scale (dark blue: rarely walked, yellow: corridors).

import * as THREE from 'three';

const COLD = new THREE.Color(0x1b2a6b);
const HOT = new THREE.Color(0xffd23f);

export class PriorOverlay {
  // `redraw()` asks the view for a frame (it draws only on demand).
  constructor(api, scene, redraw = () => {}) {
    this.api = api;
    this.scene = scene;
    this.redraw = redraw;
    this.meshes = new Map();
    this.enabled = false;
    this.visibleLevels = null;
  }

  async load(building, levels) {
    this.clear();
    this.building = building;
    this.levels = levels;
    if (this.enabled) await this.fetchAll();
  }

  async setEnabled(enabled) {
    this.enabled = enabled;
    if (enabled && this.meshes.size === 0 && this.building != null) await this.fetchAll();
    this.applyVisibility();
  }

  async fetchAll() {
    for (const level of this.levels ?? []) {
      try {
        const prior = await this.api.get(`/buildings/${this.building}/prior/hexagons?level=${level.level}`);
        this.add(level, prior);
      } catch (error) {
        console.warn(`prior for level ${level.level}:`, error.message);
      }
    }
    this.applyVisibility();
  }

  add(level, prior) {
    const hexagons = prior.hexagons ?? [];
    if (hexagons.length === 0) return;
    const geometry = new THREE.CylinderGeometry(prior.radius * 0.95, prior.radius * 0.95, 0.04, 6);
    geometry.rotateX(Math.PI / 2);
    const material = new THREE.MeshBasicMaterial({ transparent: true, opacity: 0.6, depthWrite: false });
    const mesh = new THREE.InstancedMesh(geometry, material, hexagons.length);
    const totals = hexagons.map((h) => h.counters.reduce((a, b) => a + b, 0));
    const top = Math.log1p(Math.max(...totals, 1));
    const m = new THREE.Matrix4();
    const colour = new THREE.Color();
    hexagons.forEach((h, i) => {
      m.makeTranslation(h.x, h.y, (h.z ?? level.elevation) + 0.08);
      mesh.setMatrixAt(i, m);
      mesh.setColorAt(i, colour.copy(COLD).lerp(HOT, Math.log1p(totals[i]) / top));
    });
    mesh.userData.level = level.level;
    this.meshes.set(level.level, mesh);
    this.scene.add(mesh);
  }

  setVisibleLevels(levels) {
    this.visibleLevels = levels;
    this.applyVisibility();
  }

  applyVisibility() {
    for (const [level, mesh] of this.meshes) {
      mesh.visible = this.enabled && (!this.visibleLevels || this.visibleLevels.has(level));
    }
    this.redraw();
  }

  clear() {
    for (const mesh of this.meshes.values()) {
      this.scene.remove(mesh);
      mesh.geometry.dispose();
      mesh.material.dispose();
    }
    this.meshes.clear();
  }
}
