// The view: renderer, the plan camera (top-down, orthographic, north up: the default) and the
// 3D camera (perspective, orbiting), the Potree point cloud (budget, EDL, level clipping), and
// drawing on demand: a frame is drawn only when the camera moves, data arrives or point-cloud
// nodes finish loading, so an idle page draws nothing (software GL has no time to spare). In the
// plan view the floor (the plan, and the points once the view is still) is drawn into the floor
// layer (`cloudlayer.js`); every frame draws that one texture, and the responders over it.

import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { CloudLayer } from './cloudlayer.js';
import { setMaterials, planMaterials } from './plan.js';

// potree-core's ColorEncoding.SRGB (the enum is not exported by the package).
const SRGB = 1;
// The point budget follows the frame time while frames follow each other (camera moving):
// fewer points above SLOW_MS a frame, never under MIN_POINTS.
const SLOW_MS = 45;
const MIN_POINTS = 20_000;
// While point-cloud nodes load, look again this often (ms) instead of every frame.
const LOADING_POLL_MS = 120;
// While the camera moves and frames are slow, fewer pixels are drawn (down to this share of
// the device resolution on each axis); the still frame after the motion is sharp again.
const MIN_RESOLUTION = 0.5;
const SHARP_AFTER_MS = 150;
// The plan view's still frame (the cloud layer's capture) may take this long (ms); a slower one
// cuts the point budget in proportion for the next, never under MIN_STILL_POINTS.
const STILL_MS = 250;
const MIN_STILL_POINTS = 50_000;
// While nodes load, the layer is drawn again at most this often (ms), and never more than a
// quarter of the time: each still frame costs hundreds of milliseconds in software GL (over a
// second on a busy host), nodes come in a few at a time, and the live stream must be read.
const LOADING_CAPTURE_MS = 1000;
const LOADING_CAPTURE_SHARE = 0.25;

export class View {
  constructor(container) {
    this.draw = this.draw.bind(this);
    this.container = container;
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x10141a);
    this.perspective = new THREE.PerspectiveCamera(55, 1, 0.1, 2000);
    this.perspective.up.set(0, 0, 1);
    this.perspective.position.set(30, -30, 30);
    this.plan = new THREE.OrthographicCamera(-1, 1, 1, -1, 0.1, 2000);
    this.plan.up.set(0, 1, 0);
    // No multisampling: in software GL it multiplies the fill cost.
    this.renderer = new THREE.WebGLRenderer({ antialias: false, preserveDrawingBuffer: true });
    this.pixelRatio = Math.min(window.devicePixelRatio, 2);
    this.resolution = 1;
    this.renderer.setPixelRatio(this.pixelRatio);
    container.appendChild(this.renderer.domElement);
    this.overlay = document.createElement('div');
    this.overlay.className = 'overlay';
    container.appendChild(this.overlay);
    // The labels sit on a plane moved by the screen position of a fixed world point: panning
    // moves the plane (one transform, no repaint), not each label.
    this.labelPlane = document.createElement('div');
    this.labelPlane.className = 'label-plane';
    this.overlay.appendChild(this.labelPlane);
    this.labelAnchor = new THREE.Vector3();
    this.planControls = new OrbitControls(this.plan, this.renderer.domElement);
    Object.assign(this.planControls, { enableRotate: false, screenSpacePanning: true, zoomToCursor: true });
    this.planControls.mouseButtons = { LEFT: THREE.MOUSE.PAN, MIDDLE: THREE.MOUSE.DOLLY, RIGHT: THREE.MOUSE.PAN };
    this.planControls.touches = { ONE: THREE.TOUCH.PAN, TWO: THREE.TOUCH.DOLLY_PAN };
    this.orbitControls = new OrbitControls(this.perspective, this.renderer.domElement);
    for (const controls of [this.planControls, this.orbitControls]) {
      controls.addEventListener('change', () => {
        this.cameraMoved = true;
        this.invalidate();
      });
    }
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x334455, 2.2));
    // Icons, circles and trails: drawn after the point cloud (whose eye-dome pass composites
    // over everything drawn with it), so no point ever hides a responder.
    this.overlayScene = new THREE.Scene();
    // potree-core (its code a quarter of the page's) is loaded with the first point cloud, so the
    // plan's first frame does not wait for it.
    this.potree = null;
    this.potreeRenderer = null;
    this.maxPoints = 1_000_000;
    this.layer = new CloudLayer();
    this.scene.add(this.layer.mesh);
    this.planGroups = [];
    // The budget of the plan view's still frames, adapted to their time (at most maxPoints).
    this.stillPoints = this.maxPoints;
    this.layerStale = true;
    this.captures = 0;
    this.captureMs = [];
    this.pointClouds = [];
    this.beforeFrame = [];
    this.afterFrame = [];
    this.frames = 0;
    this.frameMs = [];
    // Where each of the last frames' main-thread time went (ms): `npm run bench` reports it.
    this.stepMs = [];
    this.loadedCount = 0;
    this.pending = false;
    this.setMode('plan');
    this.resizing = new ResizeObserver(() => this.resize());
    this.resizing.observe(container);
    this.resize();
  }

  get camera() {
    return this.mode === 'plan' ? this.plan : this.perspective;
  }

  get controls() {
    return this.mode === 'plan' ? this.planControls : this.orbitControls;
  }

  // 'plan' (top-down) or '3d'. Eye-dome lighting shades depth: of little use seen from
  // straight above and a full-screen pass or two, so the plan view goes without it.
  setMode(mode) {
    this.mode = mode;
    this.planControls.enabled = mode === 'plan';
    this.orbitControls.enabled = mode !== 'plan';
    this.potreeRenderer?.setEDL({ enabled: this.edl !== false && mode !== 'plan' });
    for (const listener of this.modeListeners ?? []) listener(mode);
    this.invalidate();
  }

  onMode(listener) {
    (this.modeListeners ??= []).push(listener);
  }

  // Asks for one frame (several calls before it is drawn still draw one).
  invalidate() {
    // Nothing to draw before the plan or a cloud: the first frames would only cost the first
    // building frame their time (and their compositing).
    if (this.pending || (!this.planGroups.length && !this.pointClouds.length)) return;
    this.pending = true;
    requestAnimationFrame(this.draw);
  }

  // Compiles the shader programs of the first building frame while the plan is on its way (in
  // software GL each takes tens of milliseconds): the plan's flat materials, their layer
  // variants (drawn into the layer's texture), the layer's own, and those of `overlays`.
  warmUp(overlays) {
    const plane = new THREE.PlaneGeometry(1, 1);
    const meshes = (set) => {
      const scene = new THREE.Scene();
      for (const material of Object.values(set)) scene.add(new THREE.Mesh(plane, material));
      return scene;
    };
    this.renderer.setRenderTarget(this.layer.target);
    this.renderer.compile(meshes(planMaterials('layer')), this.plan);
    this.renderer.setRenderTarget(null);
    const screen = meshes(planMaterials('flat'));
    screen.add(new THREE.Mesh(plane, this.layer.material));
    this.renderer.compile(screen, this.plan);
    this.renderer.compile(overlays, this.plan);
    // Sent to the GPU process now, compiled there while the main thread goes on.
    this.renderer.getContext().flush();
  }

  resize() {
    const { clientWidth: w, clientHeight: h } = this.container;
    if (w === 0 || h === 0) return;
    this.width = w;
    this.height = h;
    this.perspective.aspect = w / h;
    this.perspective.updateProjectionMatrix();
    this.setPlanExtent(this.planHalfHeight ?? 10);
    this.renderer.setSize(w, h);
    this.layerStale = true;
    this.invalidate();
  }

  // The plan camera's frustum: `halfHeight` metres above and below the centre at zoom 1.
  setPlanExtent(halfHeight) {
    this.planHalfHeight = halfHeight;
    const aspect = (this.width ?? 1) / (this.height ?? 1);
    Object.assign(this.plan, { top: halfHeight, bottom: -halfHeight, left: -halfHeight * aspect, right: halfHeight * aspect });
    this.plan.updateProjectionMatrix();
  }

  // Metres per screen pixel at a point (fixed-size icons are scaled by it).
  metresPerPixel(position) {
    if (this.mode === 'plan') return (this.plan.top - this.plan.bottom) / this.plan.zoom / (this.height || 1);
    const distance = Math.max(this.perspective.position.distanceTo(position), 0.1);
    return (2 * distance * Math.tan(THREE.MathUtils.degToRad(this.perspective.fov / 2))) / (this.height || 1);
  }

  // Screen position in CSS pixels of a world point, or null when behind the camera.
  toScreen(position, out = new THREE.Vector3()) {
    out.copy(position).project(this.camera);
    if (out.z > 1) return null;
    return { x: ((out.x + 1) / 2) * this.width, y: ((1 - out.y) / 2) * this.height };
  }

  // The screen position of the label plane's origin this frame (the anchor's, or the view's
  // corner when the anchor is behind the camera); labels are placed relative to it.
  placeLabelPlane() {
    const at = this.toScreen(this.labelAnchor) ?? { x: 0, y: 0 };
    const transform = `translate(${Math.round(at.x)}px, ${Math.round(at.y)}px)`;
    if (this.labelPlane.style.transform !== transform) this.labelPlane.style.transform = transform;
    return at;
  }

  // Frames a box: from above (plan) or from the south-west, above (3D).
  frameBox(box) {
    if (box.isEmpty()) return;
    const center = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    const aspect = (this.width ?? 1) / (this.height ?? 1);
    this.setPlanExtent(Math.max(size.y / 2, size.x / 2 / aspect) * 1.1 + 0.5);
    this.plan.zoom = 1;
    this.plan.position.set(center.x, center.y, box.max.z + 50);
    this.plan.updateProjectionMatrix();
    this.planControls.target.set(center.x, center.y, box.min.z);
    this.planControls.update();
    const length = size.length();
    this.perspective.position.set(center.x - length * 0.55, center.y - length * 0.75, center.z + length * 0.6);
    this.orbitControls.target.copy(center);
    this.orbitControls.update();
    this.invalidate();
  }

  // Centres the current camera on a point; `metres` across in the plan view (zoomed), or
  // that distance away in 3D.
  centreOn(point, metres = 12) {
    const offset = this.plan.position.clone().sub(this.planControls.target);
    this.planControls.target.set(point.x, point.y, point.z);
    this.plan.position.copy(this.planControls.target).add(offset);
    this.plan.zoom = Math.max((this.planHalfHeight * 2) / metres, 0.05);
    this.plan.updateProjectionMatrix();
    this.planControls.update();
    const view = this.perspective.position.clone().sub(this.orbitControls.target).setLength(metres * 1.2);
    this.orbitControls.target.copy(point);
    this.perspective.position.copy(point).add(view);
    this.orbitControls.update();
    this.invalidate();
  }

  // potree-core, once.
  loadPotree() {
    this.potreeLoading ??= import('potree-core').then((module) => {
      this.P = module;
      this.potree = new module.Potree();
      this.potree.pointBudget = this.maxPoints;
      this.potreeRenderer = new module.PotreeRenderer({ edl: { enabled: true, strength: 0.6, radius: 1.2 } });
      this.potreeRenderer.setEDL({ enabled: this.edl !== false && this.mode !== 'plan' });
    });
    return this.potreeLoading;
  }

  // Loads a Potree 2.0 octree through `requests` (a potree-core RequestManager).
  async loadPointCloud(requests) {
    await this.loadPotree();
    const cloud = await this.potree.loadPointCloud('metadata.json', requests);
    // Fixed 2-pixel points: crisp at every zoom and cheap to fill (software GL included).
    cloud.material.size = 2;
    cloud.material.pointSizeType = this.P.PointSizeType.FIXED;
    cloud.material.shape = this.P.PointShape.CIRCLE;
    // The scan's colours are sRGB bytes and go to an sRGB canvas unchanged. potree-core 2.0.15's
    // default (sRGB in, linear out) runs its fromLinear(), whose mix() branches are swapped, so
    // every channel above ~0.08 clamps to 1 and the cloud renders white (tentone/potree-core#101,
    // fixed upstream after 2.0.15). Equal encodings skip the conversion.
    cloud.material.inputColorEncoding = SRGB;
    cloud.material.outputColorEncoding = SRGB;
    this.scene.add(cloud);
    this.pointClouds.push(cloud);
    this.layerStale = true;
    this.invalidate();
    return cloud;
  }

  removePointClouds() {
    for (const cloud of this.pointClouds) {
      this.scene.remove(cloud);
      cloud.dispose();
    }
    this.pointClouds = [];
    this.layer.content = null;
    this.invalidate();
  }

  setPointCloudVisible(visible) {
    for (const cloud of this.pointClouds) cloud.visible = visible;
    this.layerStale = true;
    this.invalidate();
  }

  setEDL(enabled) {
    this.edl = enabled;
    this.potreeRenderer?.setEDL({ enabled: enabled && this.mode !== 'plan' });
    this.invalidate();
  }

  // Drawing resolution as a share of the device's (1: sharp).
  setResolution(share) {
    if (share === this.resolution) return;
    this.resolution = share;
    this.layerStale = true;
    this.renderer.setPixelRatio(this.pixelRatio * share);
    if (this.width) this.renderer.setSize(this.width, this.height);
  }

  // The largest point budget; the budget drawn adapts below it to the frame time.
  setMaxPoints(points) {
    this.maxPoints = points;
    this.stillPoints = points;
    if (this.potree) this.potree.pointBudget = points;
    this.layerStale = true;
    this.invalidate();
  }

  // Shows only points between two heights (the selected levels), or all when `range` is null.
  clipHeights(range, bounds) {
    for (const cloud of this.pointClouds) {
      if (!range) {
        cloud.material.clipMode = this.P.ClipMode.DISABLED;
        cloud.material.setClipBoxes([]);
        continue;
      }
      const size = bounds.getSize(new THREE.Vector3());
      const center = bounds.getCenter(new THREE.Vector3());
      const height = range[1] - range[0];
      const box = this.P.createClipBox(new THREE.Vector3(size.x + 2, size.y + 2, height), new THREE.Vector3(center.x, center.y, range[0] + height / 2));
      cloud.material.clipMode = this.P.ClipMode.CLIP_OUTSIDE;
      cloud.material.setClipBoxes([box]);
    }
    this.clipKey = range ? range.join(' ') : 'all';
    this.layerStale = true;
    this.invalidate();
  }

  // Number of octree nodes whose points are loaded, over all clouds.
  loadedNodes() {
    let n = 0;
    for (const cloud of this.pointClouds) {
      cloud.pcoGeometry.root?.traverse((node) => { if (node.loaded) n += 1; });
    }
    return n;
  }

  nodesLoading() {
    return this.pointClouds.reduce((n, cloud) => n + (cloud.pcoGeometry.numNodesLoading ?? 0), 0);
  }

  // Aims the 3D camera at `target` from `position` (both [x, y, z]) and shows the 3D view.
  lookAt(position, target) {
    if (this.mode !== '3d') this.setMode('3d');
    this.perspective.position.set(...position);
    this.orbitControls.target.set(...target);
    this.orbitControls.update();
    this.invalidate();
  }

  draw(time) {
    this.pending = false;
    if (this.disposed) return;
    const started = performance.now();
    if (this.lastDraw !== undefined && this.chained) this.adaptBudget(started - this.lastDraw);
    // Damping: the controls keep moving for a few frames after the hand lets go.
    const moving = this.controls.update() || this.cameraMoved;
    this.cameraMoved = false;
    for (const step of this.beforeFrame) step(time);
    const placed = performance.now();
    const clouds = this.pointClouds.filter((cloud) => cloud.visible);
    let result = null;
    let still = true;
    const layered = this.mode === 'plan';
    if (layered) {
      // The plan view draws the floor layer: captured at once when it shows another floor, cut
      // or kind of content (the plan alone while the camera moves), and with the points once the
      // camera has not moved for SHARP_AFTER_MS (however it was moved: controls, a click on the
      // board, a script).
      const { x, y } = this.plan.position;
      const camera = `${x} ${y} ${this.plan.zoom} ${this.plan.top} ${this.plan.right}`;
      if (camera !== this.planCamera) {
        this.planCamera = camera;
        this.planCameraAt = started;
      }
      still = started - this.planCameraAt >= SHARP_AFTER_MS;
      const baked = this.planGroups.filter((group) => group.visible);
      const content = `${this.clipKey ?? 'all'}|${clouds.length}|${baked.map((group) => group.id).join(' ')}`;
      const layer = this.layer;
      if (layer.content !== content) result = this.capture(clouds, baked, content, camera, still);
      else if (still) {
        const pause = Math.max(LOADING_CAPTURE_MS, (this.captureMs.at(-1) ?? 0) / LOADING_CAPTURE_SHARE);
        const due = layer.view !== camera || !layer.full || (this.layerStale && clouds.length > 0 && (this.nodesLoading() === 0 || started - this.capturedAt >= pause));
        if (due) result = this.capture(clouds, baked, content, camera, true);
        // Nodes arriving: potree goes on choosing and loading them without a frame of points.
        else if (this.layerStale && clouds.length) {
          layer.frame(this.plan);
          result = this.potree.updatePointClouds(clouds, layer.camera, this.renderer);
        }
      }
      layer.mesh.visible = true;
      const hidden = [...baked, ...clouds];
      for (const object of hidden) object.visible = false;
      this.renderer.render(this.scene, this.camera);
      for (const object of hidden) object.visible = true;
    } else {
      // No cloud drawn (walls only, or none loaded): skip potree and its eye-dome pass, which
      // would render the scene into its target and composite it for nothing.
      this.layer.mesh.visible = false;
      if (clouds.length) result = this.potreeRenderer.updateAndRender(this.potree, clouds, this.camera, this.renderer, this.scene);
      else this.renderer.render(this.scene, this.camera);
    }
    const drawnScene = performance.now();
    this.renderer.autoClear = false;
    this.renderer.clearDepth();
    this.renderer.render(this.overlayScene, this.camera);
    this.renderer.autoClear = true;
    this.frames += 1;
    const drawnOverlay = performance.now();
    for (const step of this.afterFrame) step(time);
    const done = performance.now();
    if (this.planGroups.length) this.planDrawnAt ??= done;
    this.stepMs.push({ at: started, before: placed - started, scene: drawnScene - placed, overlay: drawnOverlay - drawnScene, after: done - drawnOverlay });
    if (this.stepMs.length > 240) this.stepMs.shift();
    this.lastDraw = started;
    this.chained = moving || this.pending;
    if (moving) this.invalidate();
    // The motion is over: one sharp frame with every point shortly after (a still view can
    // take a slow frame).
    clearTimeout(this.sharpen);
    if (!this.chained && (this.resolution < 1 || (layered ? !still || !this.layer.full || (this.layerStale && clouds.length > 0) : (this.potree?.pointBudget ?? this.maxPoints) < this.maxPoints))) {
      this.sharpen = setTimeout(() => {
        this.setResolution(1);
        if (this.mode !== 'plan' && this.potree) this.potree.pointBudget = this.maxPoints;
        this.invalidate();
      }, SHARP_AFTER_MS);
    }
    // Nodes still loading, or loaded since the last frame: look again soon, not every frame.
    const loaded = clouds.length ? this.loadedNodes() : 0;
    if (clouds.length && (this.nodesLoading() > 0 || loaded !== this.loadedCount || result?.exceededMaxLoadsToGPU)) {
      this.layerStale = true;
      clearTimeout(this.poll);
      this.poll = setTimeout(() => this.invalidate(), LOADING_POLL_MS);
    }
    this.loadedCount = loaded;
  }

  // Captures the floor layer: the plan's `baked` groups and, when `withPoints` (the view still),
  // the points, for which potree picks (and loads) the nodes in view within the still budget.
  // A capture with points is timed (until the next animation frame, when the GPU's work is
  // done) and sets the next one's budget.
  capture(clouds, baked, content, camera, withPoints) {
    const started = performance.now();
    const points = withPoints && clouds.length > 0;
    let result = null;
    // The nodes of the captured area (the view and its margin).
    this.layer.frame(this.plan);
    if (points) {
      this.potree.pointBudget = this.stillPoints;
      result = this.potree.updatePointClouds(clouds, this.layer.camera, this.renderer);
    }
    const planGroups = new Map(baked.map((group, i) => [i, group]));
    setMaterials(planGroups, 'layer');
    this.layer.capture(this.renderer, this.scene, this.plan, points ? [...baked, ...clouds] : baked);
    setMaterials(planGroups, 'flat');
    Object.assign(this.layer, { content, view: camera, full: withPoints || clouds.length === 0 });
    if (!points) return result;
    this.layerStale = false;
    this.capturedAt = started;
    this.captures += 1;
    requestAnimationFrame(() => {
      const ms = performance.now() - started;
      this.captureMs.push(ms);
      if (this.captureMs.length > 60) this.captureMs.shift();
      if (ms > STILL_MS) this.stillPoints = Math.max(MIN_STILL_POINTS, Math.round(this.stillPoints * Math.max(0.5, STILL_MS / ms)));
      else if (ms < STILL_MS / 2) this.stillPoints = Math.min(this.maxPoints, Math.round(this.stillPoints * 1.25));
    });
    return result;
  }

  // The plan's groups (one per level): drawn into the plan view's layer, not frame by frame.
  setPlan(groups) {
    this.planGroups = groups;
    this.layer.content = null;
    this.invalidate();
  }

  // Stops drawing and takes the canvas and the labels off the page.
  dispose() {
    clearTimeout(this.poll);
    clearTimeout(this.sharpen);
    this.resizing.disconnect();
    this.disposed = true;
    this.planControls.dispose();
    this.orbitControls.dispose();
    this.layer.dispose();
    this.renderer.dispose();
    this.renderer.domElement.remove();
    this.overlay.remove();
  }

  // Called with the time between two frames drawn one after the other: a slow frame cuts the
  // budget in proportion at once (at 2 frames/s there is no time to creep down); it grows back
  // only with the still frame after the motion, since every change of budget during the motion
  // sends potree loading and decoding other nodes, which costs more frames than it gains.
  adaptBudget(ms) {
    this.frameMs.push(ms);
    if (this.frameMs.length > 120) this.frameMs.shift();
    if (ms > SLOW_MS) this.setResolution(Math.max(MIN_RESOLUTION, this.resolution * 0.75));
    if (!this.pointClouds.length) return;
    const budget = this.potree.pointBudget;
    if (ms > SLOW_MS) this.potree.pointBudget = Math.max(MIN_POINTS, Math.round(budget * Math.max(0.25, SLOW_MS / ms)));
  }
}
