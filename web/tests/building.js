// The test building: a two-storey 24 x 12 m office as a Lantern GeoJSON floor plan, and a
// synthetic scan of the same walls and slabs (seeded) as an ASCII PLY for the upload.

const LEVELS = [
  { level: 0, name: 'Ground floor', elevation: 0, height: 3 },
  { level: 1, name: 'First floor', elevation: 3, height: 3 },
];

const rect = (x0, y0, x1, y1) => [[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]];
const feature = (id, kind, level, geometry, extra = {}) => ({
  type: 'Feature', id, geometry, properties: { kind, level, ...extra },
});
const line = (coordinates) => ({ type: 'LineString', coordinates });
const polygon = (ring) => ({ type: 'Polygon', coordinates: [ring] });

// Walls of one level: the outer box and a cross wall at x = 12 with a door at y 5..7.
export function walls() {
  return [
    [[0, 0], [24, 0]], [[24, 0], [24, 12]], [[24, 12], [0, 12]], [[0, 12], [0, 0]],
    [[12, 0], [12, 5]], [[12, 7], [12, 12]],
  ];
}

export function plan() {
  const features = [];
  for (const { level } of LEVELS) {
    const tag = `L${level}`;
    features.push(feature(`${tag}-outline`, 'outline', level, polygon(rect(0, 0, 24, 12))));
    walls().forEach((w, i) => features.push(feature(`${tag}-wall-${i}`, 'wall', level, line(w))));
    features.push(feature(`${tag}-door`, 'door', level, line([[12, 5], [12, 7]])));
    features.push(feature(`${tag}-west`, 'room', level, polygon(rect(0, 0, 12, 12)), { name: `West ${level}`, closed: false }));
    features.push(feature(`${tag}-east`, 'room', level, polygon(rect(12, 0, 24, 12)), { name: `East ${level}`, closed: false }));
  }
  features.push(feature('stairs', 'stairs', 0, polygon(rect(20, 1, 23, 3)), {
    from_level: 0, to_level: 1, bottom_edge: [[20, 1], [20, 3]], top_edge: [[23, 1], [23, 3]],
  }));
  features.push(feature('S1', 'gtp', 0, { type: 'Point', coordinates: [2, 6] }, { name: 'S1' }));
  return { type: 'FeatureCollection', name: 'Test office', levels: LEVELS, features };
}

// A small seeded generator (mulberry32), so the scan is the same on every run.
function random(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

// `n` points on the slabs (z = 0, 3, 6) and the walls of both levels, as ASCII PLY text.
export function scanPly(n, seed = 42) {
  const rnd = random(seed);
  const ws = walls();
  const lines = [];
  for (let i = 0; i < n; i += 1) {
    let x; let y; let z; let rgb;
    if (rnd() < 0.4) {
      x = rnd() * 24; y = rnd() * 12; z = 3 * Math.floor(rnd() * 3);
      rgb = [110 + Math.floor(rnd() * 30), 80, 60];
    } else {
      const [[ax, ay], [bx, by]] = ws[Math.floor(rnd() * ws.length)];
      const s = rnd();
      x = ax + (bx - ax) * s; y = ay + (by - ay) * s; z = rnd() * 6;
      rgb = [70, 90 + Math.floor(z * 15), 140];
    }
    lines.push(`${x.toFixed(3)} ${y.toFixed(3)} ${z.toFixed(3)} ${rgb.join(' ')}`);
  }
  const header = ['ply', 'format ascii 1.0', `element vertex ${n}`, 'property float x', 'property float y',
    'property float z', 'property uchar red', 'property uchar green', 'property uchar blue', 'end_header'];
  return `${header.join('\n')}\n${lines.join('\n')}\n`;
}
