// Labels over the view, placed in screen pixels after each frame: callsigns next to their
// icons, and room names. Callsigns that would overlap are grouped into one label ("3 at West
// 0"), so that three units at the entrance do not stack three unreadable labels.

// Icons closer than this (CSS px) share one label.
export const GROUP_PX = 44;

// Greedy grouping in the given order (the most urgent first, so its label anchors the group).
// `items`: [{ id, x, y }] in screen px -> [{ x, y, members: [item, ...] }].
export function groupByDistance(items, radius = GROUP_PX) {
  const groups = [];
  for (const item of items) {
    const near = groups.find((g) => Math.hypot(g.x - item.x, g.y - item.y) < radius);
    if (near) near.members.push(item);
    else groups.push({ x: item.x, y: item.y, members: [item] });
  }
  return groups;
}

// A pool of label elements in one container: `show(key, text, x, y, setup)` per frame, then
// `finish()` hides the ones not shown (they are kept for the next frame: no DOM churn).
export class LabelLayer {
  constructor(container, className) {
    this.container = container;
    this.className = className;
    this.elements = new Map();
    this.used = new Set();
  }

  show(key, text, x, y, setup) {
    let element = this.elements.get(key);
    if (!element) {
      element = document.createElement('div');
      element.className = this.className;
      this.container.append(element);
      this.elements.set(key, element);
    }
    if (element.textContent !== text) element.textContent = text;
    const transform = `translate(${Math.round(x)}px, ${Math.round(y)}px)`;
    if (element.style.transform !== transform) element.style.transform = transform;
    if (element.hidden) element.hidden = false;
    setup?.(element);
    this.used.add(key);
    return element;
  }

  finish() {
    for (const [key, element] of this.elements) if (!this.used.has(key) && !element.hidden) element.hidden = true;
    this.used.clear();
  }

  clear() {
    for (const element of this.elements.values()) element.remove();
    this.elements.clear();
    this.used.clear();
  }
}
