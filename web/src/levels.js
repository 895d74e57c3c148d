// The level bar: show all levels, one level, or all up to a level (a cut-away), each level with
// the number of responders on it. Listeners get the set of visible level numbers and the
// height range they cover.

// Metres of a level's top that the point-cloud cut-away leaves out (ceilings, the slab above).
const CEILING_CUT = 0.5;

export class LevelBar {
  constructor(nav) {
    this.nav = nav;
    this.levels = [];
    this.mode = 'all';
    this.level = null;
    this.listeners = [];
    this.counts = new Map();
  }

  // New levels, shown as `mode` (one floor first: the ground floor, else the lowest).
  setLevels(levels, mode = 'only') {
    this.levels = levels;
    const ground = levels.find((l) => l.level === 0) ?? [...levels].sort((a, b) => a.level - b.level)[0];
    this.mode = ground ? mode : 'all';
    this.level = ground && mode !== 'all' ? ground.level : null;
    this.render();
    this.emit();
  }

  name(level) {
    const l = this.levels.find((x) => x.level === level);
    return l?.name || `Level ${level}`;
  }

  // Responders per level: written into the buttons in place.
  setCounts(counts) {
    this.counts = counts;
    for (const span of this.nav.querySelectorAll('.count')) {
      const n = counts.get(Number(span.dataset.level)) ?? 0;
      const text = n ? String(n) : '';
      if (span.textContent !== text) span.textContent = text;
      span.title = `${n} responder${n === 1 ? '' : 's'}`;
    }
  }

  onChange(listener) {
    this.listeners.push(listener);
  }

  // mode: 'all' | 'only' | 'upto'.
  select(mode, level = null) {
    this.mode = mode;
    this.level = level;
    this.render();
    this.emit();
  }

  visible() {
    if (this.mode === 'all') return new Set(this.levels.map((l) => l.level));
    if (this.mode === 'only') return new Set([this.level]);
    return new Set(this.levels.filter((l) => l.level <= this.level).map((l) => l.level));
  }

  // [bottom, top] in metres of the visible levels, or null when all are shown. The top stops
  // CEILING_CUT below the next level's floor, so the ceiling and the slab above do not hide the rooms.
  heightRange() {
    if (this.mode === 'all') return null;
    const shown = this.levels.filter((l) => this.visible().has(l.level));
    if (shown.length === 0) return null;
    return [Math.min(...shown.map((l) => l.elevation)) - 0.3, Math.max(...shown.map((l) => l.elevation + l.height - CEILING_CUT))];
  }

  emit() {
    const visible = this.visible();
    for (const listener of this.listeners) listener(visible, this.heightRange());
  }

  render() {
    this.nav.replaceChildren();
    const all = this.button('All levels', this.mode === 'all', () => this.select('all'));
    all.dataset.mode = 'all';
    this.nav.append(all);
    for (const l of [...this.levels].reverse()) {
      const only = this.button(l.name || `Level ${l.level}`, this.mode === 'only' && this.level === l.level, () => this.select('only', l.level));
      Object.assign(only.dataset, { mode: 'only', level: l.level });
      const count = document.createElement('span');
      count.className = 'count';
      count.dataset.level = l.level;
      only.append(count);
      only.title = `Show only ${l.name}`;
      const upto = this.button('≤', this.mode === 'upto' && this.level === l.level, () => this.select('upto', l.level));
      Object.assign(upto.dataset, { mode: 'upto', level: l.level });
      upto.title = `Show all levels up to ${l.name}`;
      const row = document.createElement('div');
      row.className = 'level';
      row.append(only, upto);
      this.nav.append(row);
    }
    this.setCounts(this.counts);
  }

  button(text, on, click) {
    const b = document.createElement('button');
    const name = document.createElement('span');
    name.className = 'name';
    name.textContent = text;
    b.append(name);
    b.classList.toggle('on', on);
    b.addEventListener('click', click);
    return b;
  }
}
