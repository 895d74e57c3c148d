// The commander's viewer: sign in with a token, pick a building and an incident, and watch one
// floor from above (or the building in 3D) with the responders live, or a replay; the status
// board beside it says who needs attention.

import { Api } from './api.js';
import { View } from './scene.js';
import { buildPlan, setShaded } from './plan.js';
import { LevelBar } from './levels.js';
import { Responders } from './responders.js';
import { Board, ago, timeOfDay } from './board.js';
import { NoMotionAlarms } from './alarms.js';
import { LiveStream } from './live.js';
import { Replay } from './replay.js';
import { PriorOverlay } from './prior.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(window.location.search);
const TOKEN_KEY = 'lantern.token';
// Zoom when a responder is chosen on the board: metres across the view.
const CLOSE_UP_M = 14;

// What the browser tests read (and what an operator can inspect in the console).
const lantern = { timing: {}, plan: null, errors: [] };
window.lantern = lantern;
// Where the first frame's time goes (ms since the page opened): the bundle run, signed in, the
// WebGL view made, the plan received.
const mark = (name) => { lantern.timing[`${name}AtMs`] ??= Math.round(performance.now()); };
mark('script');

// The building to open: `?building=`, or the incident's (`?incident=` alone: the demo's link).
async function wantedBuilding(api) {
  if (params.get('building')) return params.get('building');
  const incident = params.get('incident');
  if (!incident) return null;
  try { return String((await api.get(`/incidents/${encodeURIComponent(incident)}`)).building); } catch { return null; }
}

// Everything the first frame needs is asked for at once: the sign-in, the building and its plan
// (as soon as the incident names it), and the WebGL view is made while the server answers (the
// context takes a while in software GL). The view of a refused token is thrown away.
async function signIn(token) {
  const api = new Api(token);
  const buildings = api.get('/buildings');
  const building = wantedBuilding(api);
  const first = building.then((id) => {
    if (id == null) return null;
    const data = Promise.all([api.get(`/buildings/${encodeURIComponent(id)}`), api.get(`/buildings/${encodeURIComponent(id)}/plan`)]);
    data.catch(() => {});
    return { id, data };
  });
  let view = null;
  try {
    view = new View($('view'));
    mark('view');
    const list = await buildings;
    sessionStorage.setItem(TOKEN_KEY, token);
    return { api, buildings: list, view, building, first };
  } catch (error) {
    view?.dispose();
    throw error;
  }
}

let stopApp = null;

function showLogin(message = '') {
  stopApp?.();
  stopApp = null;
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

async function start({ api, buildings, view, building: wanted, first }) {
  mark('signedIn');
  // The plan is asked for (once the incident names its building) before the page sets itself up.
  let early = await first;
  $('login').hidden = true;
  $('app').hidden = false;
  // Made while the app was hidden: its size now.
  view.resize();
  const levelBar = new LevelBar($('levels'));
  const responders = new Responders(view);
  const alarms = new NoMotionAlarms(api, responders, () => board.schedule());
  const board = new Board($('responders'), $('side-title'), responders, {
    select: (r) => choose(r),
    acknowledge: (r) => alarms.acknowledge(r).catch((error) => lantern.errors.push(`acknowledge: ${error.message}`)),
    follow: (r) => responders.follow(r.id),
    levelName: (level) => levelBar.name(level),
  });
  const prior = new PriorOverlay(api, view.scene, () => view.invalidate());
  const replay = new Replay(api, responders, {
    toggle: $('replay-toggle'), play: $('replay-play'), time: $('replay-time'), speed: $('replay-speed'), clock: $('replay-clock'),
    banner: $('replay-banner'), bannerClock: $('replay-banner-clock'), back: $('replay-back'),
  }, (active) => {
    $('app').classList.toggle('replaying', active);
    lantern.mode = active ? 'replay' : 'live';
    showLink();
  });
  Object.assign(lantern, { api, view, levelBar, responders, board, alarms, replay, prior, mode: 'live' });
  let plan = null;
  let show = 'both';
  let live = null;
  let hasCloud = false;

  // Cloud / walls / both, and the level selection, decide what is drawn.
  const applyVisibility = () => {
    const levels = levelBar.visible();
    for (const [level, group] of plan?.groups ?? []) group.visible = show !== 'cloud' && levels.has(level);
    view.setPointCloudVisible(show !== 'walls');
    if (plan) view.clipHeights(levelBar.heightRange(), plan.bounds);
    responders.setVisibleLevels(levels);
    prior.setVisibleLevels(levels);
    const note = $('view-note');
    note.hidden = !(show === 'cloud' && !hasCloud);
    note.textContent = 'This building has no point cloud: only its plan can be shown (Walls).';
  };
  // Choosing a floor frames it.
  levelBar.onChange(() => {
    applyVisibility();
    if (!plan) return;
    const box = levelBar.mode === 'only' ? plan.levelBounds.get(levelBar.level) : plan.bounds;
    if (box && !responders.following) view.frameBox(box);
  });
  for (const button of document.querySelectorAll('[data-show]')) {
    button.addEventListener('click', () => {
      show = button.dataset.show;
      document.querySelectorAll('[data-show]').forEach((b) => b.classList.toggle('on', b === button));
      applyVisibility();
    });
  }
  for (const button of document.querySelectorAll('[data-view]')) {
    button.addEventListener('click', () => setViewMode(button.dataset.view));
  }
  function setViewMode(mode) {
    view.setMode(mode);
    document.querySelectorAll('[data-view]').forEach((b) => b.classList.toggle('on', b.dataset.view === mode));
  }
  lantern.setViewMode = setViewMode;
  view.onMode((mode) => {
    if (plan) setShaded(plan.groups, mode !== 'plan');
    document.querySelectorAll('[data-view]').forEach((b) => b.classList.toggle('on', b.dataset.view === mode));
  });
  $('edl').addEventListener('change', () => view.setEDL($('edl').checked));
  $('budget').addEventListener('change', () => view.setMaxPoints(Number($('budget').value)));
  $('prior').addEventListener('change', () => prior.setEnabled($('prior').checked));
  // Narrow screens: the options and the board fold away.
  $('more').addEventListener('click', () => {
    const open = $('options').classList.toggle('open');
    $('more').setAttribute('aria-expanded', String(open));
  });
  $('side-toggle').addEventListener('click', () => {
    const folded = $('side').classList.toggle('folded');
    $('side-toggle').setAttribute('aria-expanded', String(!folded));
  });

  // A row chosen on the board: selected, its floor shown, centred and zoomed in.
  function choose(r) {
    responders.select(r.id);
    const p = responders.replaying ? r.replayed : r.state;
    if (!p) return;
    if (!levelBar.visible().has(p.level) || levelBar.mode !== 'only') levelBar.select('only', p.level);
    view.centreOn({ x: p.x, y: p.y, z: p.z }, CLOSE_UP_M);
  }

  async function loadBuilding(id) {
    const started = performance.now();
    for (const group of plan?.groups.values() ?? []) view.scene.remove(group);
    view.removePointClouds();
    // The first building's plan was asked for with the sign-in.
    const asked = early?.id === String(id) ? early.data : null;
    early = null;
    const [building, geojson] = await (asked ?? Promise.all([api.get(`/buildings/${id}`), api.get(`/buildings/${id}/plan`)]));
    mark('plan');
    plan = buildPlan(geojson);
    setShaded(plan.groups, view.mode !== 'plan');
    for (const group of plan.groups.values()) view.scene.add(group);
    view.setPlan([...plan.groups.values()]);
    lantern.plan = { counts: plan.counts, levels: plan.levels, rooms: plan.rooms.length };
    responders.setRooms(plan.rooms);
    hasCloud = Boolean(building.has_pointcloud);
    // One floor first, framed.
    levelBar.setLevels(building.levels?.length ? building.levels : plan.levels);
    mark('planBuilt');
    // The first frame with the building in it.
    await nextFrame();
    lantern.timing.firstBuildingFrameMs = performance.now() - started;
    lantern.timing.firstBuildingFrameSinceLoadMs = performance.now();
    lantern.timing.planDrawnAtMs = Math.round(view.planDrawnAt);
    prior.load(id, plan.levels);
    // The cloud streams in after the plan: the incident and its responders do not wait for it
    // (wrapped: an async function's returned promise would be waited for with it).
    const cloud = (async () => {
      if (hasCloud) {
        try {
          await view.loadPointCloud(api.pointCloudRequests(id));
          applyVisibility();
        } catch (error) {
          lantern.errors.push(`point cloud: ${error.message}`);
        }
      }
      lantern.buildingLoaded = id;
    })();
    return { cloud };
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
    alarms.setIncident(incident || null);
    if (!incident) return;
    const received = (state, at) => {
      responders.upsert(state, at);
      alarms.attach(responders.items.get(state.id));
    };
    let snapshots = 0;
    live = new LiveStream(api.liveUrl(incident), {
      onSnapshot: (message, at) => {
        for (const state of message.responders ?? []) received(state, at);
        // After the first: the stream was interrupted, and an event may have gone by unseen.
        snapshots += 1;
        if (snapshots > 1) alarms.refresh();
      },
      onUpdate: received,
      onEvent: (event) => alarms.received(event),
      onStatus: () => showLink(),
      checkToken: () => api.get(`/incidents/${encodeURIComponent(incident)}`).then(() => true, (error) => error.status !== 401 && error.status !== 403),
      onRefused: () => {
        sessionStorage.removeItem(TOKEN_KEY);
        showLogin('The server refused this token for the live stream (revoked, or the server was restarted with new tokens). Sign in again.');
      },
    });
    lantern.live = live;
  }

  // The badge says "live" only while updates arrive; otherwise a banner says since when not.
  function showLink(now = Date.now()) {
    const link = $('link');
    const banner = $('banner');
    if (lantern.mode === 'replay') {
      link.textContent = 'replay';
      link.className = 'link replay';
      banner.hidden = true;
      return;
    }
    const state = live ? live.state(now) : 'offline';
    lantern.link = state;
    const text = { live: 'live', quiet: 'no updates', connecting: 'connecting', down: 'down', refused: 'refused', offline: 'offline' }[state];
    if (link.textContent !== text) link.textContent = text;
    link.className = `link ${state === 'live' ? 'up' : state}`;
    let last = live?.lastUpdateAt ?? null;
    for (const r of responders.items.values()) if (r.lastFix != null && (last == null || r.lastFix > last)) last = r.lastFix;
    let message = '';
    if (live && state !== 'live') {
      const since = last == null ? 'No update received yet' : `No update since ${timeOfDay(last)} (${ago(now - last)} ago)`;
      const why = { quiet: 'connected, the units are silent', connecting: 'connecting', down: 'connection lost, retrying' }[state] ?? '';
      message = `${since}${why ? ` · ${why}` : ''}`;
    }
    banner.hidden = !message;
    if (banner.textContent !== message) banner.textContent = message;
  }

  // Once a second: "12 s ago", escalation, the link's honesty, the level counts. No frame is
  // drawn unless something on the canvas changed.
  const ticker = setInterval(() => {
    board.render();
    levelBar.setCounts(responders.countByLevel());
    showLink();
  }, 1000);
  // The level counts follow the data at most four times a second (DOM work, off the drawing
  // path); a commander's own action shows at once.
  let counting = null;
  const count = () => { clearTimeout(counting); counting = null; levelBar.setCounts(responders.countByLevel()); };
  responders.onChange((now) => { if (now) count(); else counting ??= setTimeout(count, 250); });
  stopApp = () => {
    clearInterval(ticker);
    live?.close();
    replay.stop();
    view.dispose();
  };

  const buildingSelect = $('building');
  buildingSelect.replaceChildren(...buildings.map((b) => new Option(b.name ?? `Building ${b.id}`, b.id)));
  const id = await wanted;
  if (id && buildings.some((b) => String(b.id) === id)) buildingSelect.value = id;
  const open = async () => {
    try {
      const { cloud } = await loadBuilding(buildingSelect.value);
      await loadIncidents(buildingSelect.value);
      await cloud;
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
