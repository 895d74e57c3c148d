// Replay of a stored incident, a mode of its own: the trails endpoint gives every fused position
// with the server's time of its message (`at`); a time bar scrubs through them and plays at
// 1-32x; the clock shows the local time of day of that server time (not each unit's own
// clock). Trails are the whole incident's up to the replayed moment, fading with age.

import { timeOfDay } from './board.js';

// Position of one responder at server time `at` (ms): the last point at or before it (null before its first).
export function positionAt(points, at) {
  let lo = 0;
  let hi = points.length - 1;
  if (hi < 0 || points[0].at > at) return null;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (points[mid].at <= at) lo = mid; else hi = mid - 1;
  }
  return { point: points[lo], index: lo };
}

export class Replay {
  // `elements`: toggle, play, time, speed, clock, banner, bannerClock, back; `onMode(active)`.
  constructor(api, responders, elements, onMode) {
    this.api = api;
    this.responders = responders;
    this.el = elements;
    this.onMode = onMode;
    this.active = false;
    this.playing = false;
    this.trails = [];
    this.el.toggle.addEventListener('click', () => (this.active ? this.stop() : this.start()));
    this.el.back.addEventListener('click', () => this.stop());
    this.el.play.addEventListener('click', () => this.setPlaying(!this.playing));
    this.el.time.addEventListener('input', () => this.seek(this.fromSlider()));
    responders.view.beforeFrame.push((time) => this.frame(time));
  }

  setIncident(incident) {
    this.incident = incident;
    if (this.active) this.stop();
  }

  async start() {
    if (!this.incident) return;
    const { responders } = await this.api.get(`/incidents/${this.incident}/trails`);
    this.trails = responders.filter((r) => r.points.length > 0);
    // Breadcrumbs in the renderer's form, with seconds of server time as their time.
    for (const r of this.trails) r.crumbs = r.points.map((p) => [p.x, p.y, p.z, p.level, p.at / 1000]);
    const times = this.trails.flatMap((r) => [r.points[0].at, r.points[r.points.length - 1].at]);
    if (times.length === 0) return;
    this.t0 = Math.min(...times);
    this.t1 = Math.max(...times);
    this.active = true;
    this.responders.replaying = true;
    this.el.toggle.classList.add('on');
    this.el.toggle.textContent = 'Back to live';
    this.el.play.disabled = false;
    this.el.time.disabled = false;
    this.el.banner.hidden = false;
    this.onMode?.(true);
    this.seek(this.t0);
    this.responders.changed(true);
  }

  stop() {
    if (!this.active) return;
    this.active = false;
    this.setPlaying(false);
    this.responders.replaying = false;
    this.responders.showLive();
    this.el.toggle.classList.remove('on');
    this.el.toggle.textContent = 'Replay';
    this.el.play.disabled = true;
    this.el.time.disabled = true;
    this.el.time.value = this.el.time.max;
    this.el.clock.textContent = '';
    this.el.banner.hidden = true;
    this.onMode?.(false);
    this.responders.changed(true);
  }

  setPlaying(playing) {
    this.playing = playing && this.active;
    this.el.play.textContent = this.playing ? '❚❚' : '▶';
    this.lastFrame = null;
    if (this.playing) this.responders.view.invalidate();
  }

  fromSlider() {
    return this.t0 + (this.el.time.value / this.el.time.max) * (this.t1 - this.t0);
  }

  // Puts every responder where it was at server time `at` (ms).
  seek(at) {
    this.at = Math.min(Math.max(at, this.t0), this.t1);
    const span = this.t1 - this.t0 || 1;
    this.el.time.value = Math.round(((this.at - this.t0) / span) * this.el.time.max);
    const clock = timeOfDay(this.at);
    this.el.clock.textContent = `${clock} (${timeOfDay(this.t0)}–${timeOfDay(this.t1)})`;
    this.el.bannerClock.textContent = clock;
    const positions = new Map();
    for (const r of this.trails) {
      const found = positionAt(r.points, this.at);
      if (!found) continue;
      positions.set(r.id, { point: found.point, trail: r.crumbs.slice(0, found.index + 1), now: this.at / 1000 });
    }
    this.responders.showReplay(positions);
  }

  frame(time) {
    if (!this.playing) return;
    if (this.lastFrame != null) {
      const speed = Number(this.el.speed.value);
      this.seek(this.at + (time - this.lastFrame) * speed);
      if (this.at >= this.t1) this.setPlaying(false);
    }
    this.lastFrame = time;
    if (this.playing) this.responders.view.invalidate();
  }
}
