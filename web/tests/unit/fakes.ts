// Test doubles for the protocol client: deterministic timers, a fake WebSocket, and a
// fake phui server that answers like server/native_protocol.cpp and checks every request
// the client sends against the server's JSON Schemas (server/schema/*.json).
import { readdirSync, readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import Ajv, { type ValidateFunction } from 'ajv';
import type { Timers, WebSocketLike } from '../../src/protocol/client';

export class FakeTimers implements Timers {
  now = 0;
  private seq = 0;
  private tasks = new Map<number, { at: number; fn: () => void }>();

  setTimeout(fn: () => void, ms: number): unknown {
    const id = ++this.seq;
    this.tasks.set(id, { at: this.now + Math.max(0, ms), fn });
    return id;
  }
  clearTimeout(h: unknown): void {
    this.tasks.delete(h as number);
  }
  pending(): number {
    return this.tasks.size;
  }
  // runs every task due up to now + ms, in time order
  advance(ms: number): void {
    const end = this.now + ms;
    for (;;) {
      let next: [number, { at: number; fn: () => void }] | null = null;
      for (const e of this.tasks) if (e[1].at <= end && (!next || e[1].at < next[1].at || (e[1].at === next[1].at && e[0] < next[0]))) next = e;
      if (!next) break;
      this.tasks.delete(next[0]);
      this.now = next[1].at;
      next[1].fn();
    }
    this.now = end;
  }
}

export class FakeSocket implements WebSocketLike {
  readyState = 0;
  protocol = '';
  readonly sent: Record<string, unknown>[] = [];
  onopen: ((ev: unknown) => void) | null = null;
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  onclose: ((ev: { code: number; reason: string }) => void) | null = null;
  onerror: ((ev: unknown) => void) | null = null;
  closedByClient: { code?: number; reason?: string } | null = null;
  constructor(
    readonly url: string,
    readonly protocols: string[],
    private readonly onSend: (s: FakeSocket, msg: Record<string, unknown>) => void,
  ) {}

  send(data: string): void {
    if (this.readyState !== 1) throw new Error('send on a socket that is not open');
    const msg = JSON.parse(data) as Record<string, unknown>;
    this.sent.push(msg);
    this.onSend(this, msg);
  }
  close(code?: number, reason?: string): void {
    if (this.readyState >= 2) return;
    this.closedByClient = { code, reason };
    this.readyState = 3;
    this.onclose?.({ code: code ?? 1005, reason: reason ?? '' });
  }
  // server side
  accept(): void {
    this.readyState = 1;
    this.protocol = 'phui.v1';
    this.onopen?.({});
  }
  refuse(): void {
    this.readyState = 3;
    this.onerror?.({});
    this.onclose?.({ code: 1006, reason: '' });
  }
  receive(msg: unknown): void {
    if (this.readyState !== 1) return;
    this.onmessage?.({ data: typeof msg === 'string' ? msg : JSON.stringify(msg) });
  }
  drop(code = 1006, reason = ''): void {
    this.readyState = 3;
    this.onclose?.({ code, reason });
  }
}

// ---- schemas ----

const schemaDir = fileURLToPath(new URL('../../../server/schema/', import.meta.url));
let ajv: Ajv | null = null;
export function schemas(): Ajv {
  if (ajv) return ajv;
  ajv = new Ajv({ allErrors: true, strict: false });
  for (const f of readdirSync(schemaDir).filter((x) => x.endsWith('.json')))
    ajv.addSchema(JSON.parse(readFileSync(schemaDir + f, 'utf8')));
  return ajv;
}
export function validator(name: string): ValidateFunction {
  const v = schemas().getSchema(`https://phui.invalid/schema/${name}.json`);
  if (!v) throw new Error(`no schema ${name}.json`);
  return v;
}
export function schemaErrors(name: string, msg: unknown): string | null {
  const v = validator(name);
  return v(msg) ? null : schemas().errorsText(v.errors);
}

// ---- a fake server ----

export const DESCRIPTION = {
  version: 1,
  scenario: 'fake',
  physics_rate_Hz: 1000,
  telemetry_rate_Hz: 100,
  features: { avatars: true, disturbances: true, load_scenario: true, record: true, spawn_vehicle: true },
  vehicles: [
    {
      name: 'alpha',
      mass_kg: 1.6,
      arm_length_m: 0.25,
      control_rate_Hz: 500,
      rotors: [0, 1, 2, 3].map((i) => ({ position_B_m: [0.25 * Math.cos(Math.PI / 4 + (i * Math.PI) / 2), 0.25 * Math.sin(Math.PI / 4 + (i * Math.PI) / 2), 0], spin: i % 2 ? -1 : 1 })),
      ring: {
        radius_m: 0.34,
        tube_radius_m: 0.01,
        sensors: [0, 1, 2, 3, 4, 5, 6, 7].map((i) => ({
          number: i + 1,
          position_B_m: [0.34 * Math.cos((i * Math.PI) / 4), 0.34 * Math.sin((i * Math.PI) / 4), 0],
          normal_B: [-Math.cos((i * Math.PI) / 4), -Math.sin((i * Math.PI) / 4), 0],
          kind: 'push_button',
          activation_N: 0.5,
          bits: 1,
        })),
      },
      backend: 'sim',
    },
  ],
  avatars: [{ name: 'hand' }],
};

export class FakeServer {
  readonly sockets: FakeSocket[] = [];
  readonly schemaViolations: string[] = [];
  token = 'T';
  autoAccept = true;
  silent = false; // accept but never reply (a hung server)
  // op => reply fields, or an error body {code, message}
  handlers = new Map<string, (msg: Record<string, unknown>) => Record<string, unknown> | { error: { code: string; message: string } }>();

  factory = (url: string, protocols: string[]): WebSocketLike => {
    const s = new FakeSocket(url, protocols, (sock, msg) => this.onRequest(sock, msg));
    this.sockets.push(s);
    if (this.autoAccept) queueMicrotask(() => s.readyState === 0 && s.accept());
    return s;
  };

  get last(): FakeSocket {
    return this.sockets[this.sockets.length - 1];
  }

  helloReply(control = false): Record<string, unknown> {
    return {
      server: { name: 'phui', version: '0.1.0', protocol: 'phui.v1' },
      session: this.sockets.length,
      control,
      capabilities: { observe: ['hello'], control: ['push'] },
      channels: ['world', 'events', 'vehicle/alpha'],
      limits: { max_message_bytes: 65536, requests_per_s: 50, request_burst: 100, max_clients: 64, min_rate_Hz: 0.1, max_rate_Hz: 100 },
      world: DESCRIPTION,
      status: { t_s: 0, seq: 0, paused: false, speed: 1, recording: false },
    };
  }

  private onRequest(sock: FakeSocket, msg: Record<string, unknown>): void {
    const op = String(msg.op);
    const err = schemaErrors(op, msg);
    if (err) this.schemaViolations.push(`${op}: ${err}`);
    if (this.silent) return;
    const reply = (fields: Record<string, unknown>) => sock.receive({ ok: true, op, id: msg.id, ...fields });
    const refuse = (code: string, message: string) => sock.receive({ ok: false, op, id: msg.id, error: { code, message } });
    const h = this.handlers.get(op);
    if (h) {
      const r = h(msg);
      if ('error' in r && typeof r.error === 'object') refuse((r.error as { code: string }).code, (r.error as { message: string }).message);
      else reply(r);
      return;
    }
    switch (op) {
      case 'hello':
        return reply(this.helloReply(false));
      case 'auth':
        return msg.token === this.token ? reply({ control: true }) : refuse('unauthorized', 'auth.token: wrong token');
      case 'subscribe':
        return String(msg.channel).startsWith('vehicle/nope')
          ? refuse('unknown_channel', `subscribe.channel: no channel "${String(msg.channel)}"`)
          : reply({ channel: msg.channel, rate_Hz: msg.rate_Hz ?? 30 });
      case 'unsubscribe':
      case 'ping':
        return reply({ t_s: 0, seq: 0 });
      default:
        return reply({});
    }
  }
}

// lets queued microtasks (socket accept, promise callbacks) run
export async function flush(): Promise<void> {
  for (let i = 0; i < 10; i++) await Promise.resolve();
}
