// PhuiClient against a fake WebSocket / fake server: hello handshake, request ids,
// refusals, timeouts, subscriptions, token, reconnect with backoff, heartbeat.
import { describe, expect, it } from 'vitest';
import { backoffDelay, DEFAULT_BACKOFF } from '../../src/protocol/backoff';
import { PhuiClient, ProtocolRefusal, type ConnectionStatus } from '../../src/protocol/client';
import { FakeServer, FakeTimers, flush } from './fakes';

function setup(opts: { heartbeat_ms?: number } = {}) {
  const server = new FakeServer();
  const timers = new FakeTimers();
  const client = new PhuiClient({
    url: 'ws://127.0.0.1:1/',
    factory: server.factory,
    timers,
    random: () => 0.5, // no jitter: delays are exactly the schedule
    request_timeout_ms: 1000,
    heartbeat_ms: opts.heartbeat_ms ?? 0,
  });
  const statuses: ConnectionStatus[] = [];
  client.on('status', (s) => statuses.push(s));
  return { server, timers, client, statuses };
}

describe('PhuiClient handshake and requests', () => {
  it('offers phui.v1, sends hello, and is open only after the hello reply', async () => {
    const { server, client } = setup();
    let hello: unknown = null;
    client.on('hello', (h) => (hello = h));
    client.start();
    expect(client.status.state).toBe('connecting');
    expect(server.last.protocols).toEqual(['phui.v1']);
    await flush();
    expect(server.last.sent[0]).toMatchObject({ op: 'hello', protocol: 'phui.v1', client: 'phui-web' });
    expect(client.status.state).toBe('open');
    expect((hello as { world: { vehicles: { name: string }[] } }).world.vehicles[0].name).toBe('alpha');
    expect(client.control.control).toBe(false);
    expect(server.schemaViolations).toEqual([]);
  });

  it('matches replies to requests by id, also out of order', async () => {
    const { server, client } = setup();
    server.autoAccept = true;
    client.start();
    await flush();
    // answer by hand, in reverse order
    server.handlers.set('get_params', () => ({ error: { code: 'x', message: 'unused' } }));
    const sock = server.last;
    const origSend = sock.send.bind(sock);
    const held: Record<string, unknown>[] = [];
    sock.send = (data: string) => {
      held.push(JSON.parse(data));
    };
    const a = client.request({ op: 'describe' });
    const b = client.request({ op: 'ping' });
    expect(held.map((m) => m.id)).toHaveLength(2);
    expect(held[0].id).not.toEqual(held[1].id);
    sock.receive({ ok: true, op: 'ping', id: held[1].id, t_s: 2, seq: 7 });
    sock.receive({ ok: true, op: 'describe', id: held[0].id, world: { version: 3 } });
    await expect(b).resolves.toMatchObject({ op: 'ping', seq: 7 });
    await expect(a).resolves.toMatchObject({ op: 'describe', world: { version: 3 } });
    sock.send = origSend;
  });

  it('rejects a refused request with the server code and message', async () => {
    const { server, client } = setup();
    client.start();
    await flush();
    server.handlers.set('set_params', () => ({ error: { code: 'invalid_field', message: 'set_params.params.admittance.mu_kg: expected > 0, got 0' } }));
    const p = client.request({ op: 'set_params', vehicle: 'alpha', params: { admittance: { mu_kg: 0 } } });
    await expect(p).rejects.toBeInstanceOf(ProtocolRefusal);
    await expect(p).rejects.toMatchObject({ code: 'invalid_field', op: 'set_params', message: expect.stringContaining('mu_kg') });
    // the schema agrees with the server: mu_kg = 0 is the one thing it flags
    expect(server.schemaViolations).toHaveLength(1);
    expect(server.schemaViolations[0]).toContain('admittance/mu_kg must be > 0');
  });

  it('reports errors that answer no request (no id) as server_error', async () => {
    const { server, client } = setup();
    const errors: { op: string; error: { code: string } }[] = [];
    client.on('server_error', (e) => errors.push(e));
    client.start();
    await flush();
    server.last.receive({ ok: false, error: { code: 'parse_error', message: 'request: not JSON' } });
    server.last.receive('this is not json');
    expect(errors.map((e) => e.error.code)).toEqual(['parse_error', 'bad_reply']);
  });

  it('times out a request the server never answers, and refuses requests while disconnected', async () => {
    const { server, timers, client } = setup();
    client.start();
    await flush();
    server.silent = true;
    const p = client.request({ op: 'ping' });
    timers.advance(999);
    let settled = false;
    p.catch(() => (settled = true));
    await flush();
    expect(settled).toBe(false);
    timers.advance(1);
    await expect(p).rejects.toMatchObject({ code: 'timeout' });
    client.stop();
    await expect(client.request({ op: 'ping' })).rejects.toMatchObject({ code: 'disconnected' });
  });

  it('fails pending requests when the connection drops', async () => {
    const { server, client } = setup();
    client.start();
    await flush();
    server.silent = true;
    const p = client.request({ op: 'ping' });
    server.last.drop(1001, 'going away');
    await expect(p).rejects.toMatchObject({ code: 'disconnected', message: expect.stringContaining('1001') });
  });
});

describe('PhuiClient subscriptions and token', () => {
  it('subscribes with the rate, delivers only subscribed telemetry, and drops channels the server ended', async () => {
    const { server, client } = setup();
    const got: string[] = [];
    client.on('telemetry', (m) => got.push(m.channel));
    void client.subscribe('world', 30); // before open: sent after hello
    client.start();
    await flush();
    await client.subscribe('vehicle/alpha', 50);
    const subs = server.last.sent.filter((m) => m.op === 'subscribe');
    expect(subs.map((m) => [m.channel, m.rate_Hz])).toEqual([
      ['world', 30],
      ['vehicle/alpha', 50],
    ]);
    server.last.receive({ op: 'telemetry', channel: 'world', seq: 1, t_s: 0.1, data: {} });
    server.last.receive({ op: 'telemetry', channel: 'vehicle/beta', seq: 1, t_s: 0.1, data: {} });
    expect(got).toEqual(['world']);
    server.last.receive({ op: 'world_changed', world: { version: 2, vehicles: [] }, unsubscribed: ['vehicle/alpha'] });
    expect([...client.subscriptions.keys()]).toEqual(['world']);
    expect(client.hello?.world.version).toBe(2);
    expect(server.schemaViolations).toEqual([]);
  });

  it('forgets a channel the server refuses as unknown', async () => {
    const { client } = setup();
    const errors: string[] = [];
    client.on('server_error', (e) => errors.push(e.error.code));
    client.start();
    await flush();
    await client.subscribe('vehicle/nope', 10);
    expect(client.subscriptions.has('vehicle/nope')).toBe(false);
    expect(errors).toEqual(['unknown_channel']);
  });

  it('grants control with the right token and refuses (and forgets) a wrong one', async () => {
    const { server, client } = setup();
    client.start();
    await flush();
    expect(await client.authenticate('wrong')).toBe(false);
    expect(client.control).toMatchObject({ control: false, token_set: false, error: expect.stringContaining('wrong token') });
    expect(await client.authenticate('T')).toBe(true);
    expect(client.control).toMatchObject({ control: true, token_set: true, error: null });
    expect(server.schemaViolations).toEqual([]);
  });
});

describe('PhuiClient reconnect', () => {
  it('reconnects with growing backoff, then restores subscriptions and control', async () => {
    const { server, timers, client, statuses } = setup();
    void client.subscribe('world', 30);
    client.start();
    await flush();
    await client.authenticate('T');
    expect(client.control.control).toBe(true);
    // the server goes away and refuses connections for a while
    server.autoAccept = false;
    server.last.drop(1006);
    expect(client.control.control).toBe(false);
    expect(client.status).toMatchObject({ state: 'waiting', attempt: 1, retry_in_ms: DEFAULT_BACKOFF.initial_ms });
    const delays: number[] = [client.status.retry_in_ms!];
    for (let k = 0; k < 5; k++) {
      timers.advance(client.status.retry_in_ms!);
      expect(client.status.state).toBe('connecting');
      server.last.refuse();
      delays.push(client.status.retry_in_ms!);
    }
    expect(delays).toEqual([0, 1, 2, 3, 4, 5].map((k) => backoffDelay(k, DEFAULT_BACKOFF, 0.5)));
    expect(delays).toEqual([250, 500, 1000, 2000, 4000, 5000]); // capped at max_ms
    // the server is back
    server.autoAccept = true;
    const before = server.sockets.length;
    timers.advance(client.status.retry_in_ms!);
    await flush();
    expect(server.sockets.length).toBe(before + 1);
    expect(client.status).toMatchObject({ state: 'open', attempt: 0 });
    const ops = server.last.sent.map((m) => m.op);
    expect(ops).toEqual(['hello', 'auth', 'subscribe']);
    expect(server.last.sent[2]).toMatchObject({ channel: 'world', rate_Hz: 30 });
    await flush();
    expect(client.control.control).toBe(true);
    expect(statuses.some((s) => s.state === 'waiting')).toBe(true);
    expect(server.schemaViolations).toEqual([]);
  });

  it('after a refused token the reconnect does not present it again', async () => {
    const { server, timers, client } = setup();
    client.start();
    await flush();
    await client.authenticate('wrong');
    server.last.drop();
    timers.advance(DEFAULT_BACKOFF.initial_ms);
    await flush();
    expect(server.last.sent.map((m) => m.op)).toEqual(['hello']);
  });

  it('stop() ends reconnecting', async () => {
    const { server, timers, client } = setup();
    client.start();
    await flush();
    server.last.drop();
    client.stop();
    const n = server.sockets.length;
    timers.advance(60_000);
    expect(server.sockets.length).toBe(n);
    expect(client.status.state).toBe('stopped');
  });

  it('drops a silent connection after a heartbeat ping times out, then reconnects', async () => {
    const { server, timers, client } = setup({ heartbeat_ms: 2000 });
    client.start();
    await flush();
    const first = server.last;
    server.silent = true;
    timers.advance(2000); // ping sent
    expect(first.sent.at(-1)).toMatchObject({ op: 'ping' });
    timers.advance(1000); // no reply within the request timeout
    await flush();
    expect(first.closedByClient?.code).toBe(4001);
    expect(client.status.state).toBe('waiting');
    server.silent = false;
    timers.advance(DEFAULT_BACKOFF.initial_ms);
    await flush();
    expect(server.last).not.toBe(first);
    expect(client.status.state).toBe('open');
  });
});

describe('backoffDelay', () => {
  it('grows geometrically, is capped, and spreads by at most ±jitter', () => {
    const o = { initial_ms: 100, factor: 3, max_ms: 2000, jitter: 0.25 };
    expect([0, 1, 2, 3].map((k) => backoffDelay(k, o, 0.5))).toEqual([100, 300, 900, 2000]);
    expect(backoffDelay(1, o, 0)).toBeCloseTo(300 * 0.75, 9);
    expect(backoffDelay(1, o, 1)).toBeCloseTo(300 * 1.25, 9);
    expect(backoffDelay(1e9, o, 0.5)).toBe(2000);
  });
});
