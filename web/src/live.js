// The incident's live stream over a websocket, reconnecting with exponential back-off (0.5 s
// doubling to 15 s, with jitter) whenever it drops, and honest about it: the link is only
// "live" while updates arrive, and a token the server refuses ends the retries (a browser
// cannot read why a websocket upgrade failed, so a failed connect asks the REST API).

// Updates must have arrived within this long for the link to count as live.
export const LIVE_WINDOW_MS = 5000;

export class LiveStream {
  // `checkToken()` resolves true when the token is still accepted (false: refused).
  constructor(url, { onSnapshot, onUpdate, onEvent, onStatus, onRefused, checkToken }) {
    this.url = url;
    this.handlers = { onSnapshot, onUpdate, onEvent, onStatus, onRefused, checkToken };
    this.delay = 500;
    this.closed = false;
    this.reconnects = 0;
    this.lastUpdateAt = null;
    this.socketUp = false;
    this.connect();
  }

  connect() {
    if (this.closed) return;
    this.setStatus('connecting');
    const socket = new WebSocket(this.url);
    this.socket = socket;
    let opened = false;
    socket.onopen = () => {
      opened = true;
      this.delay = 500;
      this.socketUp = true;
      this.setStatus('open');
    };
    socket.onmessage = (event) => {
      const receivedAt = Date.now();
      let message;
      try { message = JSON.parse(event.data); } catch { return; }
      if (message.type === 'snapshot') this.handlers.onSnapshot?.(message, receivedAt);
      else if (message.type === 'update') {
        // A snapshot says where everyone was; only an update says the stream is live.
        this.lastUpdateAt = receivedAt;
        this.handlers.onUpdate?.(message.responder, receivedAt);
      } else if (message.type === 'event') this.handlers.onEvent?.(message.event, receivedAt);
      this.setStatus(this.status);
    };
    socket.onclose = async () => {
      this.socketUp = false;
      if (this.closed) return;
      this.setStatus('down');
      // Never opened: the upgrade was refused or the server is away; only the first is final.
      if (!opened && this.handlers.checkToken) {
        const accepted = await this.handlers.checkToken().catch(() => true);
        if (!accepted) {
          this.closed = true;
          this.setStatus('refused');
          this.handlers.onRefused?.();
          return;
        }
      }
      if (this.closed) return;
      const wait = this.delay * (0.75 + Math.random() * 0.5);
      this.delay = Math.min(this.delay * 2, 15000);
      this.reconnects += 1;
      this.timer = setTimeout(() => this.connect(), wait);
    };
  }

  // 'live' (updates within LIVE_WINDOW_MS), 'quiet' (connected, nothing new), 'connecting',
  // 'down', 'refused'.
  state(now = Date.now()) {
    if (this.status === 'open') return this.lastUpdateAt != null && now - this.lastUpdateAt <= LIVE_WINDOW_MS ? 'live' : 'quiet';
    return this.status;
  }

  setStatus(status) {
    this.status = status;
    this.handlers.onStatus?.(this.state(), this);
  }

  close() {
    this.closed = true;
    clearTimeout(this.timer);
    this.socket?.close();
  }
}
