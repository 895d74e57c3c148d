// Responder colours and team shapes. A hundred colours cannot all be told apart by everyone, so
// the palette is built to be as distinct as possible for the most people: it starts with the
// Okabe-Ito set (distinct under the common colour-vision deficiencies), then adds, one at a time,
// the bright colour farthest (in OKLab) from all those chosen so far, as seen with normal vision
// and with simulated protanopia, deuteranopia and tritanopia (Machado et al. 2009). The first
// colours go to the first responders; the callsign label and the team's shape never leave
// colour as the only cue.

export const PALETTE_SIZE = 100;
// OKLab lightness of the added colours: dark blues and purples vanish on the dark background.
const MIN_LIGHTNESS = 0.65;

// Okabe-Ito, black left out (the viewer's background is dark) and blue lightened to stand out on it.
const OKABE_ITO = [0xe69f00, 0x56b4e9, 0x009e73, 0xf0e442, 0x3d8fe0, 0xd55e00, 0xcc79a7, 0xffffff];

// Machado, Oliveira and Fernandes (2009), severity 1, on linear RGB.
const DEFICIENCIES = {
  protan: [[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216], [-0.003882, -0.048116, 1.051998]],
  deutan: [[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413], [-0.011820, 0.042940, 0.968881]],
  tritan: [[1.255528, -0.076749, -0.178779], [-0.078411, 0.930809, 0.147602], [0.004733, 0.691367, 0.303900]],
};

const toLinear = (c) => (c <= 0.04045 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4);

function linearRgb(hex) {
  return [(hex >> 16) & 255, (hex >> 8) & 255, hex & 255].map((v) => toLinear(v / 255));
}

// Björn Ottosson's OKLab from linear sRGB.
function oklab([r, g, b]) {
  const l = Math.cbrt(0.4122214708 * r + 0.5363325363 * g + 0.0514459929 * b);
  const m = Math.cbrt(0.2119034982 * r + 0.6806995451 * g + 0.1073969566 * b);
  const s = Math.cbrt(0.0883024619 * r + 0.2817188376 * g + 0.6299787005 * b);
  return [
    0.2104542553 * l + 0.793617785 * m - 0.0040720468 * s,
    1.9779984951 * l - 2.428592205 * m + 0.4505937099 * s,
    0.0259040371 * l + 0.7827717662 * m - 0.808675766 * s,
  ];
}

const clamp01 = (v) => Math.min(1, Math.max(0, v));
const apply = (m, c) => m.map((row) => clamp01(row[0] * c[0] + row[1] * c[1] + row[2] * c[2]));

// A colour as seen with normal vision and with each deficiency, in OKLab.
export function views(hex) {
  const c = linearRgb(hex);
  return [oklab(c), ...Object.values(DEFICIENCIES).map((m) => oklab(apply(m, c)))];
}

const distance = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);

// The smallest OKLab distance between two colours over the four ways of seeing them.
export function worstDistance(a, b) {
  const va = views(a);
  const vb = views(b);
  return Math.min(...va.map((v, i) => distance(v, vb[i])));
}

function fromHsl(h, s, l) {
  const k = (n) => (n + h / 30) % 12;
  const a = s * Math.min(l, 1 - l);
  const f = (n) => l - a * Math.max(-1, Math.min(k(n) - 3, Math.min(9 - k(n), 1)));
  return (Math.round(f(0) * 255) << 16) | (Math.round(f(8) * 255) << 8) | Math.round(f(4) * 255);
}

function buildPalette() {
  // Candidates: light enough to read on the dark background.
  const candidates = [];
  for (let h = 0; h < 360; h += 6) {
    for (const s of [0.45, 0.7, 0.95]) for (const l of [0.5, 0.62, 0.74, 0.86]) candidates.push(fromHsl(h, s, l));
  }
  const light = candidates.filter((c) => views(c)[0][0] >= MIN_LIGHTNESS);
  candidates.length = 0;
  candidates.push(...light);
  const seen = candidates.map(views);
  const palette = [...OKABE_ITO];
  const nearest = seen.map((v) => Math.min(...palette.map((p) => minOver(v, views(p)))));
  while (palette.length < PALETTE_SIZE) {
    let best = 0;
    for (let i = 1; i < candidates.length; i += 1) if (nearest[i] > nearest[best]) best = i;
    const chosen = candidates[best];
    palette.push(chosen);
    const v = seen[best];
    for (let i = 0; i < candidates.length; i += 1) nearest[i] = Math.min(nearest[i], minOver(seen[i], v));
  }
  return palette;
}

function minOver(va, vb) {
  let m = Infinity;
  for (let i = 0; i < va.length; i += 1) m = Math.min(m, distance(va[i], vb[i]));
  return m;
}

export const PALETTE = buildPalette();

// Team shapes, in the order teams first appear: [name, polygon corners (0: a circle), rotation].
export const SHAPES = [
  ['circle', 0, 0], ['square', 4, Math.PI / 4], ['triangle', 3, Math.PI / 2], ['diamond', 4, 0],
  ['pentagon', 5, Math.PI / 2], ['hexagon', 6, 0], ['star', -5, Math.PI / 2], ['octagon', 8, Math.PI / 8],
];

// Hands out colours to responders and shapes to teams in the order they are first seen.
export class Assignments {
  constructor() {
    this.colours = new Map();
    this.shapes = new Map();
  }

  colour(responder) {
    if (!this.colours.has(responder)) this.colours.set(responder, PALETTE[this.colours.size % PALETTE.length]);
    return this.colours.get(responder);
  }

  shape(team) {
    const key = team ?? '';
    if (!this.shapes.has(key)) this.shapes.set(key, SHAPES[this.shapes.size % SHAPES.length]);
    return this.shapes.get(key);
  }
}

export const hex = (c) => `#${c.toString(16).padStart(6, '0')}`;

// The outline of a shape as 2D points on the unit circle (for the marker and the list's badge).
export function outline([, corners, rotation], segments = 32) {
  const points = [];
  if (corners === 0) {
    for (let i = 0; i < segments; i += 1) points.push(polar(1, (i / segments) * 2 * Math.PI));
  } else if (corners < 0) {
    const n = -corners;
    for (let i = 0; i < 2 * n; i += 1) points.push(polar(i % 2 ? 0.45 : 1, rotation + (i * Math.PI) / n));
  } else {
    for (let i = 0; i < corners; i += 1) points.push(polar(1, rotation + (i * 2 * Math.PI) / corners));
  }
  return points;
}

const polar = (r, a) => [r * Math.cos(a), r * Math.sin(a)];

// The team's shape as a small inline SVG (list badge), filled with the responder's colour.
export function badgeSvg(shape, colour, size = 16) {
  const ns = 'http://www.w3.org/2000/svg';
  const svg = document.createElementNS(ns, 'svg');
  svg.setAttribute('viewBox', '-1.2 -1.2 2.4 2.4');
  svg.setAttribute('width', size);
  svg.setAttribute('height', size);
  svg.setAttribute('class', 'badge');
  const polygon = document.createElementNS(ns, 'polygon');
  polygon.setAttribute('points', outline(shape).map(([x, y]) => `${x.toFixed(3)},${(-y).toFixed(3)}`).join(' '));
  polygon.setAttribute('fill', hex(colour));
  polygon.setAttribute('stroke', '#10141a');
  polygon.setAttribute('stroke-width', '0.2');
  svg.append(polygon);
  svg.dataset.shape = shape[0];
  return svg;
}
