// The commander's viewer: sign in with a token, pick a building and an incident, and watch the
// building (point cloud and floor plan), the responders live, or a replay.

import * as THREE from 'three';
import { Api } from './api.js';
import { View } from './scene.js';
import { buildPlan } from './plan.js';
import { LevelBar } from './levels.js';
import { Responders } from './responders.js';
import { LiveStream } from './live.js';
import { Replay } from './replay.js';
import { PriorOverlay } from './prior.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(window.location.search);
const TOKEN_KEY = 'lantern.token';

// What the browser tests read (and what an operator can inspect in the console).
const lantern = { timing: {}, plan: null, errors: [] };
window.lantern = lantern;

async function signIn(token) {
  const api = new Api(token);
  const buildings = await api.get('/buildings');
  sessionStorage.setItem(TOKEN_KEY, token);
  return { api, buildings };
}

function showLogin(message = '') {
  $('app').hidden = true;
  $('login').hidden = false;
  $('login-error').textContent = message;
  $('token').focus();
}

$('login').addEventListener('submit', async (event) => {
  event.preventDefault();
  try {
    start(await signIn($('token').value.trim()));
  } catch (error) {
    showLogin(refusal(error));
  }
});

function refusal(error) {
  return error.status === 401 || error.status === 403 ? 'That token is not accepted.' : error.message;
}

$('logout').addEventListener('click', () => {
  sessionStorage.removeItem(TOKEN_KEY);
  window.location.search = '';
});

async function start({ api, buildings }) {
  $('login').hidden = true;
  $('app').hidden = false;
  // `?incident=` without `?building=` (the demo's link) opens the incident's building.
  const incidentBuilding = async (incident) => {
    if (!incident) return null;
    try { return String((await api.get(`/incidents/${encodeURIComponent(incident)}`)).building); } catch { return null; }
  };
  const view = new View($('view'));
  const levelBar = new LevelBar($('levels'));
  const responders = new Responders(view, $('responders'), (level) => levelBar.select('only', level));
  const prior = new PriorOverlay(api, view.scene);
  const replay = new Replay(api, responders, {
    toggle: $('replay-toggle'), play: $('replay-play'), time: $('replay-time'), speed: $('replay-speed'), clock: $('replay-clock'),
  });
  Object.assign(lantern, { api, view, levelBar, responders, replay, prior });
  let planGroups = new Map();
  let planBounds = new THREE.Box3();
  let show = 'both';
  let live = null;

  // Cloud / walls / both, and the level selection, decide what is drawn.
  const applyVisibility = () => {
    const levels = levelBar.visible();
    for (const [level, group] of planGroups) group.visible = show !== 'cloud' && levels.has(level);
    view.setPointCloudVisible(show !== 'walls');
    view.clipHeights(levelBar.heightRange(), planBounds);
    responders.setVisibleLevels(levels);
    prior.setVisibleLevels(levels);
  };
  levelBar.onChange(applyVisibility);
  for (const button of document.querySelectorAll('[data-show]')) {
    button.addEventListener('click', () => {
      show = button.dataset.show;
      document.querySelectorAll('[data-show]').forEach((b) => b.classList.toggle('on', b === button));
      applyVisibility();
    });
  }
  $('edl').addEventListener('change', () => view.setEDL($('edl').checked));
  $('budget').addEventListener('change', () => { view.potree.pointBudget = Number($('budget').value); });
  $('prior').addEventListener('change', () => prior.setEnabled($('prior').checked));

  async function loadBuilding(id) {
    const started = performance.now();
    for (const group of planGroups.values()) view.scene.remove(group);
    view.removePointClouds();
    const [building, plan] = await Promise.all([api.get(`/buildings/${id}`), api.get(`/buildings/${id}/plan`)]);
    const built = buildPlan(plan);
    planGroups = built.groups;
    planBounds = built.bounds;
    for (const group of planGroups.values()) view.scene.add(group);
    lantern.plan = { counts: built.counts, levels: built.levels };
    levelBar.setLevels(building.levels?.length ? building.levels : built.levels);
    frame(planBounds);
    // The first frame with the building in it.
    await nextFrame();
    lantern.timing.firstBuildingFrameMs = performance.now() - started;
    lantern.timing.firstBuildingFrameSinceLoadMs = performance.now();
    prior.load(id, built.levels);
    if (building.has_pointcloud) {
      try {
        await view.loadPointCloud(api.pointCloudRequests(id));
        applyVisibility();
      } catch (error) {
        lantern.errors.push(`point cloud: ${error.message}`);
      }
    }
    lantern.buildingLoaded = id;
  }

  // Puts the whole building in view from the south-west, above.
  function frame(bounds) {
    if (bounds.isEmpty()) return;
    const center = bounds.getCenter(new THREE.Vector3());
    const size = bounds.getSize(new THREE.Vector3()).length();
    view.lookAt([center.x - size * 0.55, center.y - size * 0.75, center.z + size * 0.6], [center.x, center.y, center.z]);
  }

  async function loadIncidents(building) {
    const incidents = (await api.get('/incidents')).filter((i) => String(i.building) === String(building));
    const select = $('incident');
    select.replaceChildren(new Option('(none)', ''), ...incidents.map((i) => new Option(i.name ?? `Incident ${i.id}`, i.id)));
    const wanted = params.get('incident');
    if (wanted && incidents.some((i) => String(i.id) === wanted)) select.value = wanted;
    else if (incidents.length) select.value = incidents[incidents.length - 1].id;
    openIncident(select.value);
  }

  function openIncident(incident) {
    live?.close();
    responders.clear();
    replay.setIncident(incident || null);
    lantern.incident = incident || null;
    if (!incident) return;
    live = new LiveStream(api.liveUrl(incident), {
      onSnapshot: (message, at) => {
        for (const state of message.responders ?? []) responders.upsert(state, at);
      },
      onUpdate: (state, at) => responders.upsert(state, at),
      onStatus: (status) => {
        $('link').textContent = status === 'up' ? 'live' : status;
        $('link').classList.toggle('up', status === 'up');
        lantern.link = status;
      },
    });
    lantern.live = live;
  }

  const buildingSelect = $('building');
  buildingSelect.replaceChildren(...buildings.map((b) => new Option(b.name ?? `Building ${b.id}`, b.id)));
  const wanted = params.get('building') ?? await incidentBuilding(params.get('incident'));
  if (wanted && buildings.some((b) => String(b.id) === wanted)) buildingSelect.value = wanted;
  const open = async () => {
    try {
      await loadBuilding(buildingSelect.value);
      await loadIncidents(buildingSelect.value);
    } catch (error) {
      lantern.errors.push(error.message);
      console.error(error);
    }
  };
  buildingSelect.addEventListener('change', open);
  $('incident').addEventListener('change', () => openIncident($('incident').value));
  if (buildings.length) open();
}

const nextFrame = () => new Promise((resolve) => requestAnimationFrame(() => requestAnimationFrame(resolve)));

// A token in the address (`lantern demo` prints such a link) signs in once and is then taken out
// of the address bar, so it is neither bookmarked, nor kept in the history, nor shown over a shoulder.
function tokenFromAddress() {
  const token = params.get('token');
  if (token === null) return null;
  params.delete('token');
  const query = params.toString();
  window.history.replaceState(window.history.state, '', `${window.location.pathname}${query ? `?${query}` : ''}${window.location.hash}`);
  return token.trim() || null;
}

// Otherwise a stored token signs in without the form; a rejected one shows the form again.
const linked = tokenFromAddress();
const stored = sessionStorage.getItem(TOKEN_KEY);
if (linked) signIn(linked).then(start, (error) => showLogin(refusal(error)));
else if (stored) signIn(stored).then(start, () => showLogin('Please sign in again.'));
else showLogin();
