// The status board: one row per responder with its floor (the building's own level names), the
// room it is in, "last fix 12 s ago", its uncertainty and a state that escalates (amber after
// 5 s without a fix, red after 30 s, no-motion alarm to acknowledge). The most urgent rows are
// at the top; nothing fades. Clicking a row selects the responder and shows it.

import { badgeSvg } from './colours.js';
import { stillFor } from './alarms.js';

const RANK = { alarm: 0, lost: 1, late: 2, none: 3, ok: 4, replay: 4 };

// "12 s", "3 min", "1 h 5 min".
export function ago(ms) {
  const s = Math.max(0, Math.round(ms / 1000));
  if (s < 90) return `${s} s`;
  const min = Math.round(s / 60);
  return min < 90 ? `${min} min` : `${Math.floor(min / 60)} h ${min % 60} min`;
}

export const timeOfDay = (ms) => new Date(ms).toLocaleTimeString([], { hour: '2-digit', minute: '2-digit', second: '2-digit', hour12: false });

export class Board {
  // `actions`: { select(r), acknowledge(r), follow(r), levelName(level) }.
  constructor(list, title, responders, actions) {
    this.list = list;
    this.title = title;
    this.responders = responders;
    this.actions = actions;
    this.rows = new Map();
    this.scheduled = null;
    responders.onChange((now) => (now ? this.render() : this.schedule()));
  }

  // Data changed: the board is redrawn soon, at most four times a second (its DOM work must not
  // delay drawing the icons).
  schedule() {
    if (this.scheduled) return;
    this.scheduled = setTimeout(() => {
      this.scheduled = null;
      this.render();
    }, 250);
  }

  render(now = Date.now()) {
    clearTimeout(this.scheduled);
    this.scheduled = null;
    const rs = this.responders;
    rs.tick(now);
    const items = [...rs.items.values()];
    const key = (r) => (r.alarm ? RANK.alarm : RANK[r.status] ?? 4);
    items.sort((a, b) => key(a) - key(b) || String(a.state.callsign).localeCompare(String(b.state.callsign)));
    for (const r of items) this.renderRow(r, now);
    for (const [id, row] of this.rows) {
      if (!rs.items.has(id)) {
        row.li.remove();
        this.rows.delete(id);
      }
    }
    // Reorder only when the order changed (a move is a layout).
    const order = items.map((r) => this.rows.get(r.id).li);
    if (order.some((li, i) => this.list.children[i] !== li)) this.list.replaceChildren(...order);
    const urgent = items.filter((r) => r.alarm || r.status === 'lost' || r.status === 'late').length;
    setText(this.title, `Responders (${items.length}${urgent ? `, ${urgent} need attention` : ''})`);
  }

  renderRow(r, now) {
    let row = this.rows.get(r.id);
    if (!row) {
      row = this.row(r);
      this.rows.set(r.id, row);
    }
    const rs = this.responders;
    const shown = rs.replaying ? r.replayed : r.state;
    const s = r.state;
    setText(row.name, s.callsign ?? r.id);
    setText(row.team, s.team ?? '');
    const room = rs.roomOf(shown);
    setText(row.where, shown ? `${this.actions.levelName(shown.level)}${room?.name ? ` · ${room.name}` : ''}` : 'not yet in the replay');
    let fix;
    if (rs.replaying) fix = shown?.at ? `fix at ${timeOfDay(shown.at)}` : '';
    else fix = r.lastFix == null ? 'no fix yet' : `last fix ${ago(now - r.lastFix)} ago`;
    setText(row.fix, fix);
    setText(row.uncertainty, shown ? `±${(shown.radius95 ?? 0).toFixed(1)} m${shown.converged === false ? ' · converging' : ''}` : '');
    const state = r.alarm ? 'alarm' : r.status;
    const chip = {
      alarm: `NO MOTION ${r.alarm ? Math.round(stillFor(r.alarm, now)) : 0} s`,
      lost: `LOST ${r.lastFix == null ? '' : ago(now - r.lastFix)}`,
      late: `NO FIX ${r.lastFix == null ? '' : ago(now - r.lastFix)}`,
      none: 'WAITING',
      ok: 'OK',
      replay: 'REPLAY',
    }[state];
    setText(row.chip, chip);
    if (row.li.dataset.status !== state) row.li.dataset.status = state;
    row.ack.hidden = !r.alarm;
    row.li.classList.toggle('selected', rs.selected === r.id);
    row.follow.classList.toggle('on', rs.following === r.id);
  }

  row(r) {
    const li = document.createElement('li');
    li.dataset.responder = r.id;
    li.style.setProperty('--colour', `#${r.colour.toString(16).padStart(6, '0')}`);
    li.tabIndex = 0;
    const head = document.createElement('div');
    head.className = 'head';
    const name = document.createElement('strong');
    const team = document.createElement('span');
    team.className = 'team';
    const chip = document.createElement('span');
    chip.className = 'chip';
    head.append(badgeSvg(r.shape, r.colour), name, team, chip);
    const where = document.createElement('div');
    where.className = 'where';
    const meta = document.createElement('div');
    meta.className = 'meta';
    const fix = document.createElement('span');
    fix.className = 'fix';
    const uncertainty = document.createElement('span');
    uncertainty.className = 'uncertainty';
    meta.append(fix, uncertainty);
    const ack = document.createElement('button');
    ack.className = 'ack';
    ack.textContent = 'Acknowledge';
    ack.hidden = true;
    ack.addEventListener('click', (event) => {
      event.stopPropagation();
      this.actions.acknowledge(r);
    });
    const follow = document.createElement('button');
    follow.className = 'follow';
    follow.textContent = 'Follow';
    follow.addEventListener('click', (event) => {
      event.stopPropagation();
      this.actions.follow(r);
    });
    li.append(head, where, meta, ack, follow);
    li.addEventListener('click', () => this.actions.select(r));
    li.addEventListener('keydown', (event) => { if (event.key === 'Enter') this.actions.select(r); });
    return { li, name, team, chip, where, fix, uncertainty, ack, follow };
  }
}

function setText(element, text) {
  if (element.textContent !== text) element.textContent = text;
}
