// The 3D view: renderer, z-up camera with orbit controls, the Potree point cloud (budget, EDL,
// level clipping) and the render loop. Everything else adds objects to `scene`.

import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { CSS2DRenderer } from 'three/examples/jsm/renderers/CSS2DRenderer.js';
import { Potree, PotreeRenderer, ClipMode, createClipBox, PointSizeType, PointShape } from 'potree-core';

// potree-core's ColorEncoding.SRGB (the enum is not exported by the package).
const SRGB = 1;

export class View {
  constructor(container) {
    this.container = container;
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x10141a);
    this.camera = new THREE.PerspectiveCamera(55, 1, 0.1, 2000);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(30, -30, 30);
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
    container.appendChild(this.renderer.domElement);
    this.labels = new CSS2DRenderer();
    Object.assign(this.labels.domElement.style, { position: 'absolute', top: '0', left: '0', pointerEvents: 'none' });
    container.appendChild(this.labels.domElement);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x334455, 2.2));
    this.potree = new Potree();
    this.potree.pointBudget = 1_000_000;
    this.potreeRenderer = new PotreeRenderer({ edl: { enabled: true, strength: 0.6, radius: 1.2 } });
    this.pointClouds = [];
    this.beforeFrame = [];
    this.afterFrame = [];
    this.frames = 0;
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    this.loop = this.loop.bind(this);
    requestAnimationFrame(this.loop);
  }

  resize() {
    const { clientWidth: w, clientHeight: h } = this.container;
    if (w === 0 || h === 0) return;
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.renderer.setSize(w, h);
    this.labels.setSize(w, h);
  }

  // Loads a Potree 2.0 octree through `requests` (a potree-core RequestManager).
  async loadPointCloud(requests) {
    const cloud = await this.potree.loadPointCloud('metadata.json', requests);
    // Fixed 2-pixel points: crisp at every zoom and cheap to fill (software GL included).
    cloud.material.size = 2;
    cloud.material.pointSizeType = PointSizeType.FIXED;
    cloud.material.shape = PointShape.CIRCLE;
    // The scan's colours are sRGB bytes and go to an sRGB canvas unchanged. potree-core 2.0.15's
    // default (sRGB in, linear out) runs its fromLinear(), whose mix() branches are swapped, so
    // every channel above ~0.08 clamps to 1 and the cloud renders white (tentone/potree-core#101,
    // fixed upstream after 2.0.15). Equal encodings skip the conversion.
    cloud.material.inputColorEncoding = SRGB;
    cloud.material.outputColorEncoding = SRGB;
    this.scene.add(cloud);
    this.pointClouds.push(cloud);
    return cloud;
  }

  removePointClouds() {
    for (const cloud of this.pointClouds) {
      this.scene.remove(cloud);
      cloud.dispose();
    }
    this.pointClouds = [];
  }

  setPointCloudVisible(visible) {
    for (const cloud of this.pointClouds) cloud.visible = visible;
  }

  setEDL(enabled) {
    this.potreeRenderer.setEDL({ enabled });
  }

  // Shows only points between two heights (the selected levels), or all when `range` is null.
  clipHeights(range, bounds) {
    for (const cloud of this.pointClouds) {
      if (!range) {
        cloud.material.clipMode = ClipMode.DISABLED;
        cloud.material.setClipBoxes([]);
        continue;
      }
      const size = bounds.getSize(new THREE.Vector3());
      const center = bounds.getCenter(new THREE.Vector3());
      const height = range[1] - range[0];
      const box = createClipBox(new THREE.Vector3(size.x + 2, size.y + 2, height), new THREE.Vector3(center.x, center.y, range[0] + height / 2));
      cloud.material.clipMode = ClipMode.CLIP_OUTSIDE;
      cloud.material.setClipBoxes([box]);
    }
  }

  // Number of octree nodes whose points are loaded, over all clouds.
  loadedNodes() {
    let n = 0;
    for (const cloud of this.pointClouds) {
      cloud.pcoGeometry.root?.traverse((node) => { if (node.loaded) n += 1; });
    }
    return n;
  }

  // Aims the camera at `target` from `position` (both [x, y, z]).
  lookAt(position, target) {
    this.camera.position.set(...position);
    this.controls.target.set(...target);
    this.controls.update();
  }

  loop(time) {
    requestAnimationFrame(this.loop);
    for (const step of this.beforeFrame) step(time);
    this.controls.update();
    // No cloud drawn (walls only, or none loaded): skip potree and its eye-dome pass, which would
    // render the scene into its target and composite it for nothing (half the frame rate in software GL).
    const clouds = this.pointClouds.filter((cloud) => cloud.visible);
    if (clouds.length) this.potreeRenderer.updateAndRender(this.potree, clouds, this.camera, this.renderer, this.scene);
    else this.renderer.render(this.scene, this.camera);
    this.labels.render(this.scene, this.camera);
    this.frames += 1;
    for (const step of this.afterFrame) step(time);
  }
}
