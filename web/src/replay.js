// Replay of a stored incident: the trails endpoint gives every fused position; a time bar
// scrubs through them and plays at 1-32x.

// Position of one responder at time t: the last point at or before t (null before its first).
export function positionAt(points, t) {
  let lo = 0;
  let hi = points.length - 1;
  if (hi < 0 || points[0].t > t) return null;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (points[mid].t <= t) lo = mid; else hi = mid - 1;
  }
  return { point: points[lo], index: lo };
}

export class Replay {
  constructor(api, responders, elements) {
    this.api = api;
    this.responders = responders;
    this.el = elements;
    this.active = false;
    this.playing = false;
    this.trails = [];
    this.el.toggle.addEventListener('click', () => (this.active ? this.stop() : this.start()));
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
    const times = this.trails.flatMap((r) => [r.points[0].t, r.points[r.points.length - 1].t]);
    if (times.length === 0) return;
    this.t0 = Math.min(...times);
    this.t1 = Math.max(...times);
    this.active = true;
    this.responders.replaying = true;
    this.el.toggle.classList.add('on');
    this.el.play.disabled = false;
    this.el.time.disabled = false;
    this.seek(this.t0);
  }

  stop() {
    this.active = false;
    this.setPlaying(false);
    this.responders.replaying = false;
    this.responders.showLive();
    this.el.toggle.classList.remove('on');
    this.el.play.disabled = true;
    this.el.time.disabled = true;
    this.el.time.value = this.el.time.max;
    this.el.clock.textContent = 'live';
  }

  setPlaying(playing) {
    this.playing = playing && this.active;
    this.el.play.textContent = this.playing ? '❚❚' : '▶';
    this.lastFrame = null;
  }

  fromSlider() {
    return this.t0 + (this.el.time.value / this.el.time.max) * (this.t1 - this.t0);
  }

  // Puts every responder where it was at time t (seconds, the messages' clock).
  seek(t) {
    this.t = Math.min(Math.max(t, this.t0), this.t1);
    const span = this.t1 - this.t0 || 1;
    this.el.time.value = Math.round(((this.t - this.t0) / span) * this.el.time.max);
    this.el.clock.textContent = `${(this.t - this.t0).toFixed(1)} s / ${span.toFixed(1)} s`;
    const positions = new Map();
    for (const r of this.trails) {
      const at = positionAt(r.points, this.t);
      if (!at) continue;
      const trail = r.points.slice(Math.max(0, at.index - 60), at.index + 1).map((p) => [p.x, p.y, p.z, p.level, p.t]);
      positions.set(r.id, { ...at.point, trail });
    }
    this.responders.showReplay(positions);
  }

  frame(time) {
    if (!this.playing) return;
    if (this.lastFrame != null) {
      const speed = Number(this.el.speed.value);
      this.seek(this.t + ((time - this.lastFrame) / 1000) * speed);
      if (this.t >= this.t1) this.setPlaying(false);
    }
    this.lastFrame = time;
  }
}
