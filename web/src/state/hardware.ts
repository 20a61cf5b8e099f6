// Hardware links in the page (docs/hardware.md "Through the server"):
//   (description, world frame) => each vehicle's backend and link health (status bar)
//   (one vehicle's status, control) => which hardware buttons make sense, and why not
//   (link events) => which are warnings for the error log
// Pure functions, no DOM. The buttons mirror the server's rules so the operator is not
// offered what would be refused; the server still decides (its refusals are shown).
import type { BackendName, LinkFrame, WorldDescription, WorldEvent, WorldFrame } from '../protocol/messages';

export interface BackendStatus {
  name: string;
  backend: BackendName | 'replay';
  hasLink: boolean; // a hardware link is attached (the hardware ops exist)
  link: LinkFrame | null; // latest link block of the world channel
  healthy: boolean | null; // null: no link (or no frame yet)
  text: string; // for the status bar, e.g. "uav1: hardware · ok · hb 0.4 s · armed" (the reason of ✗ in `link`)
}

const ms = (s: number) => (s >= 1e8 ? 'never' : s < 1 ? `${Math.round(s * 1000)} ms` : `${s.toFixed(1)} s`);

// "ok · hb 0.4 s · pose 8 ms · armed · offboard · HOLD", or "✗ <reason> · ..." when
// unhealthy (`withReason` false: just "✗", for the status bar).
export function linkSummary(l: LinkFrame, withReason = true): string {
  const parts = [l.healthy ? 'ok' : withReason ? `✗ ${l.reason || 'unhealthy'}` : '✗'];
  if (l.connected) parts.push(`hb ${ms(l.heartbeat_age_s)}`, `pose ${ms(l.pose_age_s)}`);
  else parts.push(`silent ${ms(l.link_age_s)}`);
  if (l.armed) parts.push('armed');
  if (l.offboard) parts.push('offboard');
  if (l.failsafe !== 'nominal') parts.push(l.failsafe.toUpperCase());
  if (l.button_mask) parts.push(`masked 0x${l.button_mask.toString(16)}`);
  return parts.join(' · ');
}

export function vehicleBackends(d: Pick<WorldDescription, 'vehicles'> | null, w: WorldFrame | null, replay = false): BackendStatus[] {
  if (!d) return [];
  const frames = new Map((w?.vehicles ?? []).map((v) => [v.name, v]));
  return d.vehicles.map((v) => {
    const backend: BackendStatus['backend'] = replay ? 'replay' : (v.backend ?? frames.get(v.name)?.backend ?? 'sim');
    const link = (!replay && frames.get(v.name)?.link) || null;
    const hasLink = !replay && !!v.hardware;
    const healthy = hasLink && link ? link.healthy : null;
    const text = `${v.name}: ${backend}${hasLink ? (link ? ' · ' + linkSummary(link, false) : ' · link …') : ''}`;
    return { name: v.name, backend, hasLink, link, healthy, text };
  });
}

export interface HardwareButtons {
  toHardware: boolean;
  toSim: boolean;
  arm: boolean;
  disarm: boolean;
  land: boolean;
  kill: boolean;
  why: string; // what the operator should know ('' when nothing is held back)
}

const NONE: HardwareButtons = { toHardware: false, toSim: false, arm: false, disarm: false, land: false, kill: false, why: '' };

// The server's rules (server/mavlink/hardware_link.cpp, docs/hardware.md "Safety model"):
// to hardware with a healthy link; arm on hardware, healthy, nominal, not armed; to sim
// only disarmed (or killed); land on hardware unless killed; kill always.
export function hardwareButtons(s: BackendStatus | undefined, control: boolean): HardwareButtons {
  if (!s || !s.hasLink) return { ...NONE, why: s ? 'no hardware link' : '' };
  if (!control) return { ...NONE, why: 'read-only viewer' };
  const l = s.link;
  if (!l) return { ...NONE, kill: true, why: 'no link status yet' };
  const onHw = s.backend === 'hardware';
  const b: HardwareButtons = {
    toHardware: !onHw && l.healthy,
    toSim: onHw && (!l.armed || l.failsafe === 'killed'),
    arm: onHw && l.healthy && !l.armed && l.failsafe === 'nominal',
    disarm: l.connected,
    land: onHw && l.failsafe !== 'killed' && l.failsafe !== 'land',
    kill: true,
    why: '',
  };
  if (!l.healthy) b.why = `link not healthy: ${l.reason || 'unknown'}`;
  else if (onHw && l.failsafe === 'killed') b.why = 'killed: switch to sim and back before arming again';
  else if (onHw && l.failsafe !== 'nominal') b.why = `failsafe ${l.failsafe}`;
  else if (onHw && l.armed) b.why = 'armed: land (or kill) before switching to sim';
  return b;
}

// Link events the operator must notice (the rest — link_up, armed, ACKs — are news).
const WARNING_KINDS = new Set([
  'link_lost',
  'heartbeat_lost',
  'pose_lost',
  'command_rejected',
  'command_timed_out',
  'request_refused',
  'hold_entered',
  'killed',
  'button_masked',
  'geofence_violation',
  'tilt_exceeded',
  'state_invalid',
]);

export function isLinkWarning(e: WorldEvent): boolean {
  if (e.type !== 'link' || typeof e.kind !== 'string') return false;
  if (e.kind === 'land_entered') return e.detail !== 'operator'; // a failsafe landing, not the operator's
  return WARNING_KINDS.has(e.kind);
}

// "uav1 link_lost", "uav1 command_rejected component_arm_disarm (result 2)", "uav1 request_refused: arm: ..."
export function describeLinkEvent(e: WorldEvent): string {
  const parts = [`${e.vehicle ?? '?'} ${String(e.kind)}`];
  if (typeof e.command_name === 'string') parts.push(String(e.command_name));
  if (typeof e.result === 'number' && e.kind !== 'command_accepted') parts.push(`(result ${e.result})`);
  if (typeof e.sensor === 'number') parts.push(`s${e.sensor}`);
  let s = parts.join(' ');
  if (typeof e.detail === 'string' && e.detail) s += `: ${e.detail}`;
  return s;
}
