// The no-motion alarm (man-down) as the server raises it: a unit that still reports but has not
// moved for the server's `alarms.no_motion_s`. A man-down alarm cannot depend on someone having
// this page open, so the server raises it by itself, stores it as an incident event and sends it
// as Cursor on Target; the page shows the open ones (the incident's events when it opens, then
// as they come on the live stream) until a commander acknowledges them.

export class NoMotionAlarms {
  constructor(api, responders, onChange) {
    this.api = api;
    this.responders = responders;
    this.onChange = onChange;
    this.incident = null;
    // Every no-motion event seen, by id: an acknowledgement is final, whatever arrives later.
    this.events = new Map();
  }

  async setIncident(incident) {
    this.incident = incident;
    this.events = new Map();
    await this.refresh();
  }

  // The incident's events from the server: at the start, and after a snapshot (the stream was
  // interrupted, or this page fell behind, and an event may have gone by unseen).
  async refresh() {
    const incident = this.incident;
    if (!incident) return;
    try {
      const events = await this.api.get(`/incidents/${incident}/events`);
      if (incident !== this.incident) return;
      for (const event of events) this.merge(event);
      this.attachAll();
    } catch (error) {
      window.lantern?.errors.push(`alarms: ${error.message}`);
    }
  }

  // An event from the live stream (raised or acknowledged).
  received(event) {
    if (String(event.incident) !== String(this.incident)) return;
    this.merge(event);
    this.attach(this.responders.items.get(event.responder));
  }

  merge(event) {
    if (event.kind !== 'no_motion') return;
    const known = this.events.get(event.id);
    if (known?.acknowledged_at != null) return;
    this.events.set(event.id, event);
  }

  // The open alarm of a responder: its newest unacknowledged event.
  openFor(id) {
    let open = null;
    for (const event of this.events.values()) {
      if (event.responder === id && event.acknowledged_at == null && (!open || event.id > open.id)) open = event;
    }
    return open;
  }

  attachAll() {
    for (const r of this.responders.items.values()) this.attach(r);
  }

  // Shows (or clears) a responder's alarm as the server has it.
  attach(r) {
    if (!r) return;
    const open = this.openFor(r.id);
    if ((r.alarm?.id ?? null) === (open?.id ?? null)) return;
    r.alarm = open;
    this.changed();
  }

  // The commander saw it: acknowledged on the server (stored with the token's name, sent to TAK
  // as the alarm's cancellation); the server counts standing still again from now.
  async acknowledge(r) {
    const alarm = r.alarm;
    if (!alarm || !this.incident) return;
    const event = await this.api.post(`/incidents/${this.incident}/events/${alarm.id}/acknowledge`, {});
    this.received(event);
  }

  changed() {
    this.responders.tick();
    this.onChange?.();
  }
}

// Seconds an open alarm's unit has not moved: as raised, plus the time since.
export function stillFor(alarm, now = Date.now()) {
  return alarm.still_s + Math.max(0, now - alarm.at) / 1000;
}
