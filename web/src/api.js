// The server's REST API (docs/api.md) with the commander's bearer token.

export class Api {
  constructor(token, base = '') {
    this.token = token;
    this.base = base;
  }

  headers(extra = {}) {
    return { Authorization: `Bearer ${this.token}`, ...extra };
  }

  // GET a JSON resource; errors carry the server's message and the HTTP status.
  async get(path) {
    return this.request(path, { headers: this.headers() });
  }

  // POST a JSON body, JSON answer.
  async post(path, body) {
    return this.request(path, { method: 'POST', headers: this.headers({ 'Content-Type': 'application/json' }), body: JSON.stringify(body) });
  }

  async request(path, init) {
    const response = await fetch(`${this.base}/api/v1${path}`, init);
    if (!response.ok) {
      let message = response.statusText;
      try { message = (await response.json()).message ?? message; } catch { /* not JSON */ }
      const error = new Error(`${path}: ${response.status} ${message}`);
      error.status = response.status;
      throw error;
    }
    return response.json();
  }

  // The websocket URL of an incident's live stream (browsers cannot set headers on it).
  liveUrl(incident) {
    const origin = this.base || window.location.origin;
    const ws = origin.replace(/^http/, 'ws');
    return `${ws}/api/v1/incidents/${incident}/live?token=${encodeURIComponent(this.token)}`;
  }

  // A potree-core RequestManager: every octree request (Range included) carries the token.
  pointCloudRequests(building) {
    const root = `${this.base}/api/v1/buildings/${building}/pointcloud/`;
    return {
      getUrl: async (url) => (url.startsWith('http') || url.startsWith('/') ? url : `${root}${url}`),
      fetch: async (input, init = {}) => fetch(input, { ...init, headers: { ...(init.headers ?? {}), ...this.headers() } }),
    };
  }
}
