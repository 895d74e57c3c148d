// The no-motion alarm (man-down): a unit that still reports but has stood within MOVE_M of one
// spot for the configured time. The page raises it on the server (stored as an incident event,
// sent as Cursor on Target) and it stays until the commander acknowledges it.

import { stillSeconds } from './responders.js';

// Moving less than this (metres) counts as not moving: the fused position wanders a little.
export const MOVE_M = 1.0;
export const DEFAULT_SECONDS = 30;
const STORAGE_KEY = 'lantern.noMotionSeconds';

export class NoMotionAlarms {
  constructor(api, responders, onChange) {
    this.api = api;
    this.responders = responders;
    this.onChange = onChange;
    this.incident = null;
    // Open alarms by responder, as the server has them.
    this.open = new Map();
    const stored = Number(localStorage.getItem(STORAGE_KEY));
    this.seconds = stored > 0 ? stored : DEFAULT_SECONDS;
  }

  setSeconds(seconds) {
    if (!(seconds > 0)) return;
    this.seconds = seconds;
    localStorage.setItem(STORAGE_KEY, String(seconds));
    this.checkAll();
  }

  // A new incident: its open alarms (raised by any viewer, before a reload) are shown again.
  async setIncident(incident) {
    this.incident = incident;
    this.open = new Map();
    if (!incident) return;
    try {
      const events = await this.api.get(`/incidents/${incident}/events`);
      for (const event of events) {
        if (event.kind !== 'no_motion' || event.acknowledged_at != null || incident !== this.incident) continue;
        this.open.set(event.responder, event);
      }
      this.checkAll();
    } catch (error) {
      window.lantern?.errors.push(`alarms: ${error.message}`);
    }
  }

  checkAll() {
    for (const r of this.responders.items.values()) this.check(r);
  }

  // Raises the alarm of a responder that reports (a fix within the late threshold) and has
  // not moved for `seconds`; an open event from the server is attached as it is.
  check(r) {
    if (this.responders.replaying) return;
    const known = this.open.get(r.id);
    if (known && !r.alarm) {
      r.alarm = known;
      this.changed();
    }
    if (r.alarm) return;
    r.still = stillSeconds(r.breadcrumbs, MOVE_M, r.acknowledgedUntil);
    if (r.still < this.seconds || this.responders.status(r) !== 'ok') return;
    const p = r.state;
    r.alarm = { id: null, responder: r.id, still_s: r.still, at: Date.now() };
    this.changed();
    if (!this.incident) return;
    this.api.post(`/incidents/${this.incident}/events`, {
      kind: 'no_motion', responder: r.id, still_s: Math.round(r.still * 10) / 10, x: p.x, y: p.y, z: p.z, level: p.level,
    }).then((event) => {
      if (r.alarm) r.alarm = event;
      this.open.set(r.id, event);
      this.changed();
    }, (error) => {
      // Still shown and still to acknowledge here; the server did not store it.
      if (r.alarm) r.alarm.error = error.message;
      window.lantern?.errors.push(`alarm not stored: ${error.message}`);
      this.changed();
    });
  }

  // The commander saw it: acknowledged on the server; standing still counts again from now.
  async acknowledge(r) {
    const alarm = r.alarm;
    if (!alarm) return;
    if (alarm.id != null && this.incident) await this.api.post(`/incidents/${this.incident}/events/${alarm.id}/acknowledge`, {});
    this.open.delete(r.id);
    r.alarm = null;
    r.acknowledgedUntil = r.breadcrumbs.at(-1)?.[4] ?? -Infinity;
    this.changed();
  }

  changed() {
    this.responders.tick();
    this.onChange?.();
  }
}
