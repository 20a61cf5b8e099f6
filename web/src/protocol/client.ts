// PhuiClient: the page's connection to `phui serve` (native protocol phui.v1).
//   (requests) => frames with ids; (replies) => resolved/rejected promises by id
//   (subscriptions wanted) => subscribe requests, re-sent after every reconnect
//   (socket closed) => reconnect with exponential backoff until stop()
//   (token) => auth after every hello; control granted or refused
// Transport-agnostic: takes a WebSocket factory and timers, so tests drive it with a fake.
import { backoffDelay, DEFAULT_BACKOFF, type BackoffOptions } from './backoff';
import { Emitter } from './emitter';
import type {
  ErrorReply,
  EventsMessage,
  HelloReply,
  OkReply,
  ProtocolErrorBody,
  Request,
  RequestId,
  TelemetryMessage,
  WorldChangedMessage,
} from './messages';

// The part of the DOM WebSocket the client uses.
export interface WebSocketLike {
  readonly readyState: number; // 0 connecting, 1 open, 2 closing, 3 closed
  readonly protocol?: string;
  send(data: string): void;
  close(code?: number, reason?: string): void;
  onopen: ((ev: unknown) => void) | null;
  onmessage: ((ev: { data: unknown }) => void) | null;
  onclose: ((ev: { code: number; reason: string }) => void) | null;
  onerror: ((ev: unknown) => void) | null;
}

export type WebSocketFactory = (url: string, protocols: string[]) => WebSocketLike;

export interface Timers {
  setTimeout(fn: () => void, ms: number): unknown;
  clearTimeout(handle: unknown): void;
}

const realTimers: Timers = {
  setTimeout: (fn, ms) => globalThis.setTimeout(fn, ms),
  clearTimeout: (h) => globalThis.clearTimeout(h as ReturnType<typeof setTimeout>),
};

// A refused or failed request: the server's {code, message}, or a local code
// ("disconnected", "timeout", "bad_reply").
export class ProtocolRefusal extends Error {
  readonly code: string;
  readonly op: string;
  constructor(op: string, body: ProtocolErrorBody) {
    super(body.message);
    this.name = 'ProtocolRefusal';
    this.code = body.code;
    this.op = op;
  }
}

export type ConnectionState = 'idle' | 'connecting' | 'open' | 'waiting' | 'stopped';

export interface ConnectionStatus {
  state: ConnectionState;
  attempt: number; // failed attempts since the last successful hello
  retry_in_ms: number | null; // state "waiting": delay until the next attempt
  url: string;
  last_close: { code: number; reason: string } | null;
}

export interface ControlStatus {
  control: boolean; // this client may send control operations
  token_set: boolean;
  error: string | null; // why control was refused (wrong token, ...)
}

export interface ClientEvents {
  status: ConnectionStatus;
  hello: HelloReply;
  control: ControlStatus;
  telemetry: TelemetryMessage;
  events: EventsMessage;
  world_changed: WorldChangedMessage;
  server_error: { op: string; error: ProtocolErrorBody }; // errors without a pending request
}

export interface ClientOptions {
  url: string;
  factory?: WebSocketFactory;
  timers?: Timers;
  random?: () => number; // jitter of the backoff
  backoff?: BackoffOptions;
  request_timeout_ms?: number;
  heartbeat_ms?: number; // ping period while open (a silent server is dropped); 0: none
  client_name?: string;
}

interface Pending {
  op: string;
  resolve: (r: OkReply) => void;
  reject: (e: ProtocolRefusal) => void;
  timer: unknown;
}

export const PROTOCOL = 'phui.v1';

// refusals that a retry cannot fix (rate_limited, busy, timeout can be retried)
const PERMANENT_REFUSALS = new Set(['unknown_channel', 'unknown_vehicle', 'invalid_field', 'invalid_request', 'unknown_field']);

export class PhuiClient extends Emitter<ClientEvents> {
  private readonly opt: Required<Omit<ClientOptions, 'factory'>> & { factory: WebSocketFactory };
  private ws: WebSocketLike | null = null;
  private status_: ConnectionStatus;
  private control_: ControlStatus = { control: false, token_set: false, error: null };
  private token: string | null = null;
  private nextId = 1;
  private pending = new Map<RequestId, Pending>();
  private wanted = new Map<string, number>(); // channel => rate_Hz
  private retryTimer: unknown = null;
  private heartbeatTimer: unknown = null;
  private hello_: HelloReply | null = null;

  constructor(options: ClientOptions) {
    super();
    this.opt = {
      url: options.url,
      factory:
        options.factory ??
        ((url, protocols) => new WebSocket(url, protocols) as unknown as WebSocketLike),
      timers: options.timers ?? realTimers,
      random: options.random ?? Math.random,
      backoff: options.backoff ?? DEFAULT_BACKOFF,
      request_timeout_ms: options.request_timeout_ms ?? 5000,
      heartbeat_ms: options.heartbeat_ms ?? 5000,
      client_name: options.client_name ?? 'phui-web',
    };
    this.status_ = { state: 'idle', attempt: 0, retry_in_ms: null, url: options.url, last_close: null };
  }

  get status(): ConnectionStatus {
    return { ...this.status_ };
  }
  get control(): ControlStatus {
    return { ...this.control_ };
  }
  get hello(): HelloReply | null {
    return this.hello_;
  }
  get subscriptions(): ReadonlyMap<string, number> {
    return this.wanted;
  }

  // Connects (and keeps reconnecting until stop()).
  start(): void {
    if (this.status_.state !== 'idle' && this.status_.state !== 'stopped') return;
    this.status_.attempt = 0;
    this.connect();
  }

  stop(): void {
    this.cancelRetry();
    this.stopHeartbeat();
    const ws = this.ws;
    this.ws = null;
    this.failPending('disconnected', 'client stopped');
    if (ws) {
      detach(ws);
      try {
        ws.close(1000, 'client stopped');
      } catch {
        /* already closed */
      }
    }
    this.setStatus({ state: 'stopped', retry_in_ms: null });
  }

  // Sends a request; resolves with the ok reply, rejects with ProtocolRefusal.
  request<T extends OkReply = OkReply>(req: Request): Promise<T> {
    const op = typeof req.op === 'string' ? req.op : '?';
    if (!this.ws || this.status_.state !== 'open' || this.ws.readyState !== 1) {
      return Promise.reject(new ProtocolRefusal(op, { code: 'disconnected', message: `${op}: not connected to the server` }));
    }
    return this.send<T>(this.ws, req);
  }

  // Channels are re-subscribed after every reconnect; resubscribing changes the rate.
  subscribe(channel: string, rate_Hz: number): Promise<OkReply | null> {
    this.wanted.set(channel, rate_Hz);
    if (this.status_.state !== 'open') return Promise.resolve(null);
    return this.sendSubscribe(channel, rate_Hz);
  }

  unsubscribe(channel: string): Promise<OkReply | null> {
    if (!this.wanted.delete(channel) || this.status_.state !== 'open') return Promise.resolve(null);
    return this.request({ op: 'unsubscribe', channel }).catch((e: ProtocolRefusal) => {
      if (e.code !== 'not_subscribed' && e.code !== 'disconnected') this.emit('server_error', { op: 'unsubscribe', error: e });
      return null;
    });
  }

  // Presents the token (now and after every reconnect). Resolves with whether control
  // was granted; a refused token is forgotten.
  async authenticate(token: string): Promise<boolean> {
    this.token = token;
    this.setControl({ token_set: true, error: null });
    if (this.status_.state !== 'open') return false;
    return this.sendAuth();
  }

  // Back to a read-only viewer (the server keeps the session's grant until reconnect,
  // so the connection is renewed).
  dropControl(): void {
    this.token = null;
    this.setControl({ control: false, token_set: false, error: null });
    if (this.ws) this.ws.close(1000, 'control dropped');
  }

  // ---- connection ----

  private connect(): void {
    this.cancelRetry();
    this.setStatus({ state: 'connecting', retry_in_ms: null });
    let ws: WebSocketLike;
    try {
      ws = this.opt.factory(this.opt.url, [PROTOCOL]);
    } catch (e) {
      this.scheduleRetry({ code: 1006, reason: String(e) });
      return;
    }
    this.ws = ws;
    ws.onopen = () => {
      if (this.ws !== ws) return;
      this.send<HelloReply>(ws, { op: 'hello', client: this.opt.client_name, protocol: PROTOCOL })
        .then((h) => this.onHello(ws, h))
        .catch((e: ProtocolRefusal) => {
          if (this.ws !== ws) return;
          this.emit('server_error', { op: 'hello', error: e });
          ws.close(4000, 'hello failed');
        });
    };
    ws.onmessage = (ev) => {
      if (this.ws === ws) this.onFrame(ev.data);
    };
    ws.onerror = () => {
      /* the close event follows */
    };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      detach(ws);
      this.stopHeartbeat();
      this.failPending('disconnected', `connection closed (${ev.code}${ev.reason ? ': ' + ev.reason : ''})`);
      this.setControl({ control: false });
      this.scheduleRetry({ code: ev.code, reason: ev.reason });
    };
  }

  private onHello(ws: WebSocketLike, h: HelloReply): void {
    if (this.ws !== ws) return;
    this.hello_ = h;
    this.setStatus({ state: 'open', attempt: 0, retry_in_ms: null });
    this.setControl({ control: h.control === true });
    this.emit('hello', h);
    if (this.token) void this.sendAuth();
    for (const [channel, rate] of this.wanted) void this.sendSubscribe(channel, rate);
    this.startHeartbeat(ws);
  }

  private scheduleRetry(close: { code: number; reason: string }): void {
    const delay = backoffDelay(this.status_.attempt, this.opt.backoff, this.opt.random());
    this.setStatus({ state: 'waiting', attempt: this.status_.attempt + 1, retry_in_ms: delay, last_close: close });
    this.retryTimer = this.opt.timers.setTimeout(() => {
      this.retryTimer = null;
      this.connect();
    }, delay);
  }

  private cancelRetry(): void {
    if (this.retryTimer !== null) this.opt.timers.clearTimeout(this.retryTimer);
    this.retryTimer = null;
  }

  private startHeartbeat(ws: WebSocketLike): void {
    this.stopHeartbeat();
    if (this.opt.heartbeat_ms <= 0) return;
    const beat = () => {
      this.heartbeatTimer = this.opt.timers.setTimeout(() => {
        if (this.ws !== ws) return;
        this.send(ws, { op: 'ping' })
          .then(beat)
          .catch((e: ProtocolRefusal) => {
            // no answer at all: the link is dead even if TCP has not noticed; reconnect
            if (e.code === 'timeout' && this.ws === ws) ws.close(4001, 'heartbeat timeout');
            else if (this.ws === ws) beat();
          });
      }, this.opt.heartbeat_ms);
    };
    beat();
  }

  private stopHeartbeat(): void {
    if (this.heartbeatTimer !== null) this.opt.timers.clearTimeout(this.heartbeatTimer);
    this.heartbeatTimer = null;
  }

  // ---- requests ----

  private send<T extends OkReply>(ws: WebSocketLike, req: Request): Promise<T> {
    const id = `c${this.nextId++}`;
    const op = String(req.op);
    return new Promise<T>((resolve, reject) => {
      const timer = this.opt.timers.setTimeout(() => {
        if (this.pending.delete(id))
          reject(new ProtocolRefusal(op, { code: 'timeout', message: `${op}: no reply within ${this.opt.request_timeout_ms} ms` }));
      }, this.opt.request_timeout_ms);
      this.pending.set(id, { op, resolve: resolve as (r: OkReply) => void, reject, timer });
      try {
        ws.send(JSON.stringify({ ...req, id }));
      } catch (e) {
        this.opt.timers.clearTimeout(timer);
        this.pending.delete(id);
        reject(new ProtocolRefusal(op, { code: 'disconnected', message: `${op}: send failed: ${String(e)}` }));
      }
    });
  }

  private sendSubscribe(channel: string, rate_Hz: number): Promise<OkReply | null> {
    return this.request({ op: 'subscribe', channel, rate_Hz }).catch((e: ProtocolRefusal) => {
      if (e.code === 'disconnected') return null; // re-sent after the reconnect
      // the server will never serve it: do not re-send it after every reconnect
      if (PERMANENT_REFUSALS.has(e.code)) this.wanted.delete(channel);
      this.emit('server_error', { op: 'subscribe', error: e });
      return null;
    });
  }

  private sendAuth(): Promise<boolean> {
    const token = this.token;
    if (!token) return Promise.resolve(false);
    return this.request({ op: 'auth', token })
      .then((r) => {
        const granted = r.control === true;
        this.setControl({ control: granted, error: granted ? null : 'the server did not grant control' });
        return granted;
      })
      .catch((e: ProtocolRefusal) => {
        if (e.code === 'disconnected') return false;
        if (e.code === 'unauthorized') {
          this.token = null;
          this.setControl({ control: false, token_set: false, error: e.message });
        } else {
          this.setControl({ control: false, error: e.message });
        }
        return false;
      });
  }

  private failPending(code: string, message: string): void {
    const all = [...this.pending.values()];
    this.pending.clear();
    for (const p of all) {
      this.opt.timers.clearTimeout(p.timer);
      p.reject(new ProtocolRefusal(p.op, { code, message: `${p.op}: ${message}` }));
    }
  }

  // ---- incoming ----

  private onFrame(data: unknown): void {
    if (typeof data !== 'string') {
      this.emit('server_error', { op: '', error: { code: 'bad_reply', message: 'server sent a binary frame' } });
      return;
    }
    let msg: unknown;
    try {
      msg = JSON.parse(data);
    } catch {
      this.emit('server_error', { op: '', error: { code: 'bad_reply', message: 'server sent a frame that is not JSON' } });
      return;
    }
    if (typeof msg !== 'object' || msg === null) return;
    const m = msg as Record<string, unknown>;
    if (m.op === 'telemetry' && typeof m.channel === 'string') {
      if (this.wanted.has(m.channel)) this.emit('telemetry', m as unknown as TelemetryMessage);
      return;
    }
    if (m.op === 'events' && Array.isArray(m.events)) {
      this.emit('events', m as unknown as EventsMessage);
      return;
    }
    if (m.op === 'world_changed' && typeof m.world === 'object') {
      const wc = m as unknown as WorldChangedMessage;
      for (const c of wc.unsubscribed ?? []) this.wanted.delete(c);
      if (this.hello_) this.hello_ = { ...this.hello_, world: wc.world };
      this.emit('world_changed', wc);
      return;
    }
    if (typeof m.ok === 'boolean') {
      const id = m.id as RequestId | undefined;
      const p = id !== undefined ? this.pending.get(id) : undefined;
      if (!p) {
        if (m.ok === false) {
          const er = m as unknown as ErrorReply;
          this.emit('server_error', { op: er.op ?? '', error: er.error ?? { code: 'bad_reply', message: 'error without body' } });
        }
        return;
      }
      this.pending.delete(id!);
      this.opt.timers.clearTimeout(p.timer);
      if (m.ok === true) p.resolve(m as unknown as OkReply);
      else {
        const er = m as unknown as ErrorReply;
        p.reject(new ProtocolRefusal(p.op, er.error ?? { code: 'bad_reply', message: `${p.op}: refused without a reason` }));
      }
    }
  }

  private setStatus(patch: Partial<ConnectionStatus>): void {
    this.status_ = { ...this.status_, ...patch };
    this.emit('status', this.status);
  }

  private setControl(patch: Partial<ControlStatus>): void {
    const next = { ...this.control_, ...patch };
    if (next.control === this.control_.control && next.token_set === this.control_.token_set && next.error === this.control_.error)
      return;
    this.control_ = next;
    this.emit('control', this.control);
  }
}

function detach(ws: WebSocketLike): void {
  ws.onopen = ws.onmessage = ws.onclose = ws.onerror = null;
}
