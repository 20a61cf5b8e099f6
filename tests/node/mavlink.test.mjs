// MAVLink v2 interop: phui's codec (through `phui mavlink encode|decode|table`) against
// node-mavlink, an independent implementation generated from the MAVLink XML.
//   1. frames built by node-mavlink decode in phui with the same values
//   2. frames built by phui parse in node-mavlink with the same values, byte-identical to
//      node-mavlink's own serialisation of those values
//   3. phui's message table (ids, CRC_EXTRA, lengths, every field's offset and type)
//      equals node-mavlink's generated classes
//   4. signing: node-signed frames verify in phui, phui-signed frames verify in node
// The phui binary is $PHUI_BIN (scripts/test sets it), else ../../build/phui.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { existsSync } from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { finished } from 'node:stream/promises';
import {
  minimal, common, MavLinkProtocolV2, MavLinkPacketSplitter, MavLinkPacketParser, MavLinkPacketSignature,
} from 'node-mavlink';

const here = path.dirname(fileURLToPath(import.meta.url));
const PHUI_BIN = process.env.PHUI_BIN || path.resolve(here, '../../build/phui');
const REGISTRY = { ...minimal.REGISTRY, ...common.REGISTRY };
const SAMPLES_PER_TYPE = 24;

function phui(args, input = '') {
  assert.ok(existsSync(PHUI_BIN), `phui binary not found at ${PHUI_BIN} (build it, or set PHUI_BIN)`);
  const r = spawnSync(PHUI_BIN, ['mavlink', ...args], { input, encoding: 'utf8', maxBuffer: 256 << 20 });
  if (r.error) throw r.error;
  assert.equal(r.status, 0, `phui mavlink ${args.join(' ')} failed: ${r.stderr}`);
  return r.stdout;
}
const jsonLines = (text) => text.split('\n').filter((l) => l.trim()).map((l) => JSON.parse(l));

// ---- deterministic values (mulberry32), covering each type's whole range

function rng(seed) {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0);
  };
}

const scratch = new DataView(new ArrayBuffer(8));
// float32-exact values only (what a float field can hold), so both sides agree exactly
const SPECIAL_FLOATS = [NaN, Infinity, -Infinity, -0, 1e-45, -3.4028234663852886e38, 1, 0.1].map(Math.fround);

function randomValue(type, next) {
  switch (type) {
    case 'uint8_t': case 'uint8_t_mavlink_version': case 'char': return next() & 0xff;
    case 'int8_t': return ((next() & 0xff) << 24) >> 24;
    case 'uint16_t': return next() & 0xffff;
    case 'int16_t': return ((next() & 0xffff) << 16) >> 16;
    case 'uint32_t': return next() >>> 0;
    case 'int32_t': return next() | 0;
    case 'uint64_t': return (BigInt(next()) << 32n) | BigInt(next());
    case 'int64_t': return BigInt.asIntN(64, (BigInt(next()) << 32n) | BigInt(next()));
    case 'float': {
      if (next() % 8 === 0) return SPECIAL_FLOATS[next() % SPECIAL_FLOATS.length];
      scratch.setUint32(0, next());
      const f = scratch.getFloat32(0);  // any float32 bit pattern: denormals, huge, tiny
      return Number.isNaN(f) ? NaN : f;
    }
    case 'double': {
      scratch.setUint32(0, next());
      scratch.setUint32(4, next());
      const d = scratch.getFloat64(0);
      return Number.isNaN(d) ? NaN : d;
    }
    default: throw new Error(`no generator for ${type}`);
  }
}

// A node-mavlink message with random fields; sample 0 is all zeros (trimmed to nothing),
// sample 1 has only its first field set (everything after it trimmed).
function randomMessage(clazz, next, sample) {
  const msg = new clazz();
  clazz.FIELDS.forEach((f, i) => {
    const base = f.type.replace('[]', '');
    const zero = base.endsWith('64_t') ? 0n : 0;
    const value = () => (sample === 0 || (sample === 1 && i > 0) ? zero : randomValue(base, next));
    msg[f.name] = f.length ? Array.from({ length: f.length }, value) : value();
  });
  return msg;
}

// JSON text for phui: 64-bit integers as strings, non-finite floats as strings, and -0
// kept (JSON.stringify would write it as 0).
function toJson(v) {
  if (typeof v === 'bigint') return `"${v}"`;
  if (typeof v === 'number') {
    if (Number.isNaN(v)) return '"NaN"';
    if (v === Infinity) return '"Infinity"';
    if (v === -Infinity) return '"-Infinity"';
    if (Object.is(v, -0)) return '-0.0';
    return String(v);
  }
  if (Array.isArray(v)) return `[${v.map(toJson).join(',')}]`;
  if (v && typeof v === 'object') return `{${Object.entries(v).map(([k, x]) => `${JSON.stringify(k)}:${toJson(x)}`).join(',')}}`;
  return JSON.stringify(v);
}

// phui's JSON value back to what node-mavlink would hold
function fromPhui(v, type) {
  if (Array.isArray(v)) return v.map((x) => fromPhui(x, type));
  if (type.endsWith('64_t')) return BigInt(v);
  if (v === 'NaN') return NaN;
  if (v === 'Infinity') return Infinity;
  if (v === '-Infinity') return -Infinity;
  return v;
}

// exact equality: float32 values survive both codecs bit for bit (NaN == NaN, -0 != 0)
function assertSame(actual, expected, where) {
  if (Array.isArray(expected)) {
    assert.equal(actual.length, expected.length, `${where}: array length`);
    expected.forEach((e, i) => assertSame(actual[i], e, `${where}[${i}]`));
  } else {
    assert.ok(Object.is(actual, expected) || (typeof expected === 'bigint' && actual === expected),
      `${where}: got ${String(actual)}, expected ${String(expected)}`);
  }
}

function samples() {
  const table = JSON.parse(phui(['table']));
  const next = rng(20240601);
  const out = [];
  for (const entry of table) {
    const clazz = REGISTRY[entry.id];
    for (let s = 0; s < SAMPLES_PER_TYPE; ++s) {
      out.push({
        entry, clazz, msg: randomMessage(clazz, next, s),
        seq: next() & 0xff, sysid: next() & 0xff, compid: next() & 0xff,
      });
    }
  }
  return out;
}

async function parseWithNode(buffers) {
  const splitter = new MavLinkPacketSplitter();
  const parser = new MavLinkPacketParser();
  const packets = [];
  splitter.pipe(parser);
  parser.on('data', (p) => packets.push(p));
  for (const b of buffers) splitter.write(b);
  splitter.end();
  await finished(parser);
  return { packets, splitter };
}

// ---- 3. the table

test('message table equals node-mavlink: ids, CRC_EXTRA, lengths, field offsets and types', () => {
  const table = JSON.parse(phui(['table']));
  assert.equal(table.length, 15);
  let fieldsChecked = 0;
  for (const entry of table) {
    const clazz = REGISTRY[entry.id];
    assert.ok(clazz, `node-mavlink has no message ${entry.id} (${entry.name})`);
    assert.equal(clazz.MSG_NAME, entry.name);
    assert.equal(clazz.MSG_ID, entry.id, entry.name);
    assert.equal(clazz.MAGIC_NUMBER, entry.crc_extra, `${entry.name} CRC_EXTRA`);
    assert.equal(clazz.PAYLOAD_LENGTH, entry.payload_len, `${entry.name} payload length`);
    assert.deepEqual(entry.fields.map((f) => f.name), clazz.FIELDS.map((f) => f.source), `${entry.name} field order`);
    for (const nf of clazz.FIELDS) {
      const ours = entry.fields.find((f) => f.name === nf.source);
      const where = `${entry.name}.${nf.source}`;
      assert.equal(ours.offset, nf.offset, `${where} offset`);
      assert.equal(ours.type, nf.type.replace('[]', '').replace('_mavlink_version', ''), `${where} type`);
      assert.equal(ours.array_length, nf.length, `${where} array length`);
      assert.equal(ours.element_size, nf.size, `${where} element size`);
      assert.equal(ours.extension, nf.extension, `${where} extension`);
      ++fieldsChecked;
    }
  }
  assert.equal(fieldsChecked, 152);  // every field of the 15 messages
});

// ---- 1. node-mavlink -> phui

test('frames built by node-mavlink decode in phui with the same values', () => {
  const all = samples();
  const lines = all.map(({ clazz, msg, seq, sysid, compid }) =>
    new MavLinkProtocolV2(sysid, compid).serialize(msg, seq).toString('hex'));
  const out = jsonLines(phui(['decode'], `${lines.join('\n')}\n`));
  assert.equal(out.length, all.length, 'one decoded frame per line');
  out.forEach((d, i) => {
    const { entry, clazz, msg, seq, sysid, compid } = all[i];
    const where = `line ${i + 1} (${entry.name}, sample ${i % SAMPLES_PER_TYPE})`;
    assert.equal(d.error, undefined, `${where}: ${JSON.stringify(d)}`);
    assert.equal(d.line, i + 1);
    assert.equal(d.msg, entry.name, where);
    assert.deepEqual([d.seq, d.sysid, d.compid], [seq, sysid, compid], where);
    assert.equal(d.len, Buffer.from(lines[i], 'hex')[1], `${where}: trimmed length as sent`);
    for (const f of clazz.FIELDS) {
      assertSame(fromPhui(d.fields[f.source], f.type), msg[f.name], `${where} ${f.source}`);
    }
  });
  // node-mavlink trims an all-zero payload to length 0: phui zero-fills it
  assert.ok(out.some((d) => d.len === 0));
});

test('node-mavlink frames in a noisy byte stream are all recovered, in order', () => {
  const next = rng(7);
  const all = samples().filter((_, i) => i % 3 === 0);
  const parts = [];
  for (const { msg, seq, sysid, compid } of all) {
    const noise = Buffer.alloc(next() % 48);
    for (let k = 0; k < noise.length; ++k) noise[k] = next() % 4 === 0 ? 0xfd : next() & 0xff;
    parts.push(noise, new MavLinkProtocolV2(sysid, compid).serialize(msg, seq));
  }
  const out = jsonLines(phui(['decode'], `${Buffer.concat(parts).toString('hex')}\n`));
  assert.deepEqual(out.map((d) => [d.msg, d.seq]), all.map((s) => [s.entry.name, s.seq]));
});

// ---- 2. phui -> node-mavlink

test('frames built by phui parse in node-mavlink with the same values and identical bytes', async () => {
  const all = samples();
  const input = all.map(({ entry, clazz, msg, seq, sysid, compid }) => {
    const fields = {};
    for (const f of clazz.FIELDS) fields[f.source] = msg[f.name];
    return toJson({ msg: entry.name, seq, sysid, compid, fields });
  });
  const hex = phui(['encode'], `${input.join('\n')}\n`).trim().split('\n');
  assert.equal(hex.length, all.length);

  let identical = 0;
  hex.forEach((h, i) => {
    const { clazz, msg, seq, sysid, compid } = all[i];
    const theirs = new MavLinkProtocolV2(sysid, compid).serialize(msg, seq).toString('hex');
    // the one permitted difference: an all-zero payload, which phui sends as one zero
    // byte (MAVLink keeps at least one) and node-mavlink as none
    if (theirs.slice(2, 4) === '00') {
      assert.equal(h.slice(2, 4), '01', `line ${i + 1}: all-zero payload keeps one byte`);
    } else {
      assert.equal(h, theirs, `line ${i + 1} (${clazz.MSG_NAME}): bytes differ from node-mavlink's`);
      ++identical;
    }
  });
  assert.ok(identical >= all.length - 15);

  const { packets, splitter } = await parseWithNode(hex.map((h) => Buffer.from(h, 'hex')));
  assert.equal(splitter.invalidPackages, 0, 'node-mavlink saw no CRC error');
  assert.equal(packets.length, all.length);
  packets.forEach((p, i) => {
    const { clazz, msg, seq, sysid, compid } = all[i];
    const where = `frame ${i + 1} (${clazz.MSG_NAME})`;
    assert.equal(p.protocol.name, 'MAV_V2');
    assert.equal(p.header.msgid, clazz.MSG_ID, where);
    assert.deepEqual([p.header.seq, p.header.sysid, p.header.compid], [seq, sysid, compid], where);
    const data = p.protocol.data(p.payload, clazz);
    for (const f of clazz.FIELDS) assertSame(data[f.name], msg[f.name], `${where} ${f.source}`);
  });
});

test('phui rejects what it cannot encode, naming the line and field', () => {
  const r = spawnSync(PHUI_BIN, ['mavlink', 'encode'], {
    input: '{"msg":"HEARTBEAT","fields":{"type":1}}\n{"msg":"COMMAND_LONG","fields":{"command":70000}}\n',
    encoding: 'utf8',
  });
  assert.equal(r.status, 1);
  assert.match(r.stderr, /line 2: COMMAND_LONG\.command: 70000 is out of range for uint16_t/);
});

// ---- 4. signing

const KEY = MavLinkPacketSignature.key('phui interop key');  // SHA-256 of a passphrase, 32 bytes

test('frames signed by node-mavlink verify in phui; tampering is caught', () => {
  const next = rng(11);
  const protocol = new MavLinkProtocolV2(42, 1, MavLinkProtocolV2.IFLAG_SIGNED);
  const ms = Date.UTC(2024, 5, 1, 12, 0, 0);
  const frames = [];
  for (let i = 0; i < 10; ++i) {
    const msg = randomMessage(common.SetAttitudeTarget, next, 2 + i);
    frames.push(protocol.sign(protocol.serialize(msg, i), 3 + i, KEY, ms + i));
  }
  const tampered = Buffer.from(frames[0]);
  tampered[tampered.length - 1] ^= 0x01;  // last signature byte
  const lines = [...frames, tampered].map((b) => b.toString('hex')).join('\n');

  const out = jsonLines(phui(['decode', '--key', KEY.toString('hex')], `${lines}\n`));
  assert.equal(out.length, 11);
  out.slice(0, 10).forEach((d, i) => {
    assert.equal(d.signed, true);
    assert.equal(d.signature_verified, true, `frame ${i}`);
    assert.equal(d.link_id, 3 + i);
    assert.equal(BigInt(d.timestamp), BigInt(ms + i - Date.UTC(2015, 0, 1)) * 100n, 'units of 10 µs since 2015');
  });
  assert.equal(out[10].error, 'bad_signature');

  // without a key phui accepts them unverified, or drops them when told to
  const unkeyed = jsonLines(phui(['decode'], `${lines}\n`));
  assert.ok(unkeyed.every((d) => d.signed && !d.signature_verified));
  const strict = jsonLines(phui(['decode', '--reject-unverified'], `${frames[0].toString('hex')}\n`));
  assert.equal(strict[0].error, 'signed_rejected');
});

test('frames signed by phui verify in node-mavlink', async () => {
  const input = [0, 1, 2].map((i) => toJson({
    msg: 'HEARTBEAT', seq: i, sysid: 1, compid: 1,
    fields: { type: 2, autopilot: 12, custom_mode: 1000 + i },
    sign: { key: KEY.toString('hex'), link_id: 5, timestamp: `${123456789 + i}` },
  }));
  const hex = phui(['encode'], `${input.join('\n')}\n`).trim().split('\n');
  const { packets, splitter } = await parseWithNode(hex.map((h) => Buffer.from(h, 'hex')));
  assert.equal(splitter.invalidPackages, 0);
  assert.equal(packets.length, 3);
  packets.forEach((p, i) => {
    assert.ok(p.signature, 'signed');
    assert.equal(p.signature.linkId, 5);
    assert.equal(p.signature.timestamp, 123456789 + i);
    assert.equal(p.signature.matches(KEY), true, 'signature verifies with the key');
    assert.equal(p.signature.matches(MavLinkPacketSignature.key('another key')), false);
    assert.equal(p.protocol.data(p.payload, minimal.Heartbeat).customMode, 1000 + i);
  });
});
