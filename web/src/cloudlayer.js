// The plan view's point-cloud layer: the floor slice of the cloud as drawn from straight above in
// the last still frame, kept as a texture on a rectangle where it was taken. In software GL the
// points are most of a frame; while the camera moves, and for frames that only move icons, one
// textured rectangle stands in for them (panning moves it with the plan, zooming scales it), and
// the points are drawn again once the view is still.

import * as THREE from 'three';

// The texture's bytes go to the canvas unchanged: the scan's sRGB colours as the points wrote
// them (a built-in material would convert them once more).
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
  gl_FragColor = texture2D(map, vUv);
}`;

export class CloudLayer {
  constructor() {
    this.target = new THREE.WebGLRenderTarget(1, 1, { depthBuffer: true, minFilter: THREE.LinearFilter, magFilter: THREE.LinearFilter });
    this.target.texture.generateMipmaps = false;
    this.material = new THREE.ShaderMaterial({
      uniforms: { map: { value: this.target.texture } },
      vertexShader: VERTEX,
      fragmentShader: FRAGMENT,
      transparent: true,
      depthTest: false,
      depthWrite: false,
    });
    this.mesh = new THREE.Mesh(new THREE.PlaneGeometry(1, 1), this.material);
    this.mesh.name = 'cloud layer';
    // First of everything: the plan's walls and rooms are drawn over it, as over the points.
    this.mesh.renderOrder = -1000;
    this.mesh.frustumCulled = false;
    this.mesh.visible = false;
    // What the texture shows (clip range, budget...), null before the first capture.
    this.key = null;
    this.size = new THREE.Vector2();
  }

  // Draws the `clouds` of `scene` alone, as the orthographic `camera` (straight down, north up)
  // sees them, into the texture at the canvas's resolution, and puts the rectangle where they are.
  capture(renderer, scene, camera, clouds, key) {
    renderer.getDrawingBufferSize(this.size);
    if (this.target.width !== this.size.x || this.target.height !== this.size.y) this.target.setSize(this.size.x, this.size.y);
    const shown = [];
    for (const child of scene.children) {
      if (child.visible && !clouds.includes(child)) {
        child.visible = false;
        shown.push(child);
      }
    }
    const background = scene.background;
    const clearColour = renderer.getClearColor(new THREE.Color());
    const clearAlpha = renderer.getClearAlpha();
    scene.background = null;
    renderer.setClearColor(0x000000, 0);
    renderer.setRenderTarget(this.target);
    renderer.clear();
    renderer.render(scene, camera);
    renderer.setRenderTarget(null);
    renderer.setClearColor(clearColour, clearAlpha);
    scene.background = background;
    for (const child of shown) child.visible = true;
    const width = (camera.right - camera.left) / camera.zoom;
    const height = (camera.top - camera.bottom) / camera.zoom;
    this.mesh.position.set(camera.position.x, camera.position.y, 0);
    this.mesh.scale.set(width, height, 1);
    this.key = key;
  }

  dispose() {
    this.target.dispose();
    this.material.dispose();
    this.mesh.geometry.dispose();
  }
}
