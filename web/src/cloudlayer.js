// The plan view's layer: the floor as drawn from straight above in the last capture (the plan's
// walls, doors, stairs, rooms, and the point cloud's floor slice once the view is still), kept as
// one opaque texture on a rectangle where it was taken, a margin wider than the view. In software
// GL the plan's transparent meshes and the points cost most of a frame; while the camera moves
// and for frames that only move icons, one textured rectangle stands in for all of them
// (panning moves it with the plan, zooming scales it), and the floor is captured again once the
// view is still.

import * as THREE from 'three';

// Captured beyond each edge of the view, as a share of its width and height: a pan of that much
// still shows the floor before the next capture.
export const MARGIN = 0.2;

// The texture's bytes go to the canvas unchanged: the scan's sRGB colours as the points wrote
// them, and the plan's in its layer materials (`plan.js`); a built-in material would convert them
// once more.
const VERTEX = `
varying vec2 vUv;
void main() {
  vUv = uv;
  gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
}`;
const FRAGMENT = `
uniform sampler2D map;
varying vec2 vUv;
void main() {
  gl_FragColor = vec4(texture2D(map, vUv).rgb, 1.0);
}`;

export class CloudLayer {
  constructor() {
    // Nearest texels: cheaper to sample in software GL, and exact while a pan keeps the zoom.
    this.target = new THREE.WebGLRenderTarget(1, 1, { depthBuffer: true, minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter });
    this.target.texture.generateMipmaps = false;
    this.material = new THREE.ShaderMaterial({
      uniforms: { map: { value: this.target.texture } },
      vertexShader: VERTEX,
      fragmentShader: FRAGMENT,
      depthTest: false,
      depthWrite: false,
      blending: THREE.NoBlending,
    });
    this.mesh = new THREE.Mesh(new THREE.PlaneGeometry(1, 1), this.material);
    this.mesh.name = 'floor layer';
    // First of everything: the responders and the prior map are drawn over it.
    this.mesh.renderOrder = -1000;
    this.mesh.frustumCulled = false;
    this.mesh.visible = false;
    this.camera = new THREE.OrthographicCamera();
    // What the texture shows: the content (floor, cut, what is shown) and the camera it was taken
    // with, whether with the points; null before the first capture.
    this.content = null;
    this.view = null;
    this.full = false;
    this.size = new THREE.Vector2();
    this.background = new THREE.Color();
  }

  // The capture's camera: `camera`'s, MARGIN wider on every side.
  frame(camera) {
    this.camera.copy(camera);
    const grow = 1 + 2 * MARGIN;
    Object.assign(this.camera, { left: camera.left * grow, right: camera.right * grow, top: camera.top * grow, bottom: camera.bottom * grow });
    this.camera.updateProjectionMatrix();
    this.camera.updateMatrixWorld();
  }

  // Draws `objects` (of `scene`, those visible) as the orthographic `camera` (straight down, north
  // up) sees them, MARGIN wider on every side, into the texture at the canvas's resolution, over
  // the scene's background, and puts the rectangle where they are.
  capture(renderer, scene, camera, objects) {
    renderer.getDrawingBufferSize(this.size);
    const width = Math.round(this.size.x * (1 + 2 * MARGIN));
    const height = Math.round(this.size.y * (1 + 2 * MARGIN));
    if (this.target.width !== width || this.target.height !== height) this.target.setSize(width, height);
    const hidden = [];
    for (const child of scene.children) {
      if (child.visible && !objects.includes(child)) {
        child.visible = false;
        hidden.push(child);
      }
    }
    this.frame(camera);
    const grow = 1 + 2 * MARGIN;
    const background = scene.background;
    const clearColour = renderer.getClearColor(new THREE.Color());
    const clearAlpha = renderer.getClearAlpha();
    // The background's sRGB numbers, written as they are (as the layer materials write theirs).
    const srgb = (background ?? new THREE.Color(0x000000)).getRGB({ r: 0, g: 0, b: 0 }, THREE.SRGBColorSpace);
    this.background.setRGB(srgb.r, srgb.g, srgb.b, THREE.LinearSRGBColorSpace);
    scene.background = null;
    // (Set with the target bound: three.js converts a clear colour for the canvas, not for a texture.)
    renderer.setRenderTarget(this.target);
    renderer.setClearColor(this.background, 1);
    renderer.clear();
    renderer.render(scene, this.camera);
    renderer.setRenderTarget(null);
    renderer.setClearColor(clearColour, clearAlpha);
    scene.background = background;
    for (const child of hidden) child.visible = true;
    this.mesh.position.set(camera.position.x, camera.position.y, 0);
    this.mesh.scale.set(((camera.right - camera.left) * grow) / camera.zoom, ((camera.top - camera.bottom) * grow) / camera.zoom, 1);
  }

  dispose() {
    this.target.dispose();
    this.material.dispose();
    this.mesh.geometry.dispose();
  }
}
