// The incident's live stream over a websocket, reconnecting with exponential back-off
// (0.5 s doubling to 15 s, with jitter) whenever it drops.

export class LiveStream {
  constructor(url, { onSnapshot, onUpdate, onStatus }) {
    this.url = url;
    this.handlers = { onSnapshot, onUpdate, onStatus };
    this.delay = 500;
    this.closed = false;
    this.reconnects = 0;
    this.connect();
  }

  connect() {
    if (this.closed) return;
    this.handlers.onStatus?.('connecting');
    const socket = new WebSocket(this.url);
    this.socket = socket;
    socket.onopen = () => {
      this.delay = 500;
      this.handlers.onStatus?.('up');
    };
    socket.onmessage = (event) => {
      const receivedAt = Date.now();
      let message;
      try { message = JSON.parse(event.data); } catch { return; }
      if (message.type === 'snapshot') this.handlers.onSnapshot?.(message, receivedAt);
      else if (message.type === 'update') this.handlers.onUpdate?.(message.responder, receivedAt);
    };
    socket.onclose = () => {
      if (this.closed) return;
      this.handlers.onStatus?.('down');
      const wait = this.delay * (0.75 + Math.random() * 0.5);
      this.delay = Math.min(this.delay * 2, 15000);
      this.reconnects += 1;
      this.timer = setTimeout(() => this.connect(), wait);
    };
  }

  close() {
    this.closed = true;
    clearTimeout(this.timer);
    this.socket?.close();
  }
}
