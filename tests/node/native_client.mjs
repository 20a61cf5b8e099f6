// NativeClient: a phui.v1 client on the npm `ws` package that records its traffic (into
// `recorded.server` / `.client` / `.pairs`, for the schema checks at the end of a test file)
// and waits for messages by predicate. Shared by the Node test files.
import assert from 'node:assert/strict';
import WebSocket from 'ws';

export class NativeClient {
  constructor(url, { protocols = undefined, recorded = { server: [], client: [] } } = {}) {
    this.recorded = recorded;
    this.ws = new WebSocket(url, protocols);
    this.messages = [];
    this.waiters = [];
    this.nextId = 1;
    this.ws.on('message', (data, isBinary) => {
      assert.equal(isBinary, false, 'the native protocol sends text frames only');
      const msg = JSON.parse(data.toString());
      this.recorded.server.push(msg);
      this.messages.push(msg);
      this.waiters = this.waiters.filter((w) => !(w.pred(msg) && (w.resolve(msg), true)));
    });
    this.opened = new Promise((resolve, reject) => {
      this.ws.once('open', resolve);
      this.ws.once('error', reject);
    });
    this.closed = new Promise((resolve) => this.ws.once('close', (code) => resolve(code)));
  }
  // What a timeout message adds after "timeout waiting for …" (subclasses: their context).
  timeoutContext() {
    return '';
  }
  wait(pred, ms = 10000, what = 'a message') {
    const old = this.messages.find(pred);
    if (old) return Promise.resolve(old);
    return new Promise((resolve, reject) => {
      const t = setTimeout(() => reject(new Error(`timeout waiting for ${what}${this.timeoutContext()}`)), ms);
      this.waiters.push({ pred, resolve: (m) => { clearTimeout(t); resolve(m); } });
    });
  }
  send(req) {
    this.recorded.client.push(req);
    this.ws.send(JSON.stringify(req));
  }
  async request(req) {
    const id = this.nextId++;
    const sent = { ...req, id };
    this.send(sent);
    const reply = await this.wait((m) => m.id === id && 'ok' in m, 10000, `the reply to ${req.op}`);
    this.recorded.pairs?.push({ req: sent, reply });
    return reply;
  }
  close() {
    this.ws.close();
    return this.closed;
  }
}
